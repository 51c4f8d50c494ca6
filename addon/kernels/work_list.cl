/* Work lists: live-path compaction for the wavefront (core/integrator.py).
 *
 * Every launch after the camera rays covers all path slots, as before, but work item j serves slot list[j]
 * while j < *count and nothing after: the lanes without a live path are the last ones, so on a GPU whole warps
 * exit at once instead of most warps carrying a few live lanes. Lists are built on the device with an atomic
 * counter, and kernels read the count from its buffer, so the host never waits for a bounce to learn it.
 *
 * Which position a slot gets depends on the order the atomics run in, so nothing may depend on the work item:
 * every per-path quantity (rays, hits, path state, sampler state, alpha-test seed, film pixel) is indexed by
 * the slot. */
#ifndef CLRT_WORK_LIST_CL
#define CLRT_WORK_LIST_CL

/* The slot this work item serves, or -1 (the list is shorter: return). */
HOT_INLINE int work_item_slot(__global const int *list, __global const int *count)
{
    int j = get_global_id(0);
    return j < *count ? list[j] : -1;
}

/* After the camera rays or a shade: the slots of the live paths (`active`, which the camera sets and shade
 * clears when a path ends) and of the shadow rays shade wrote (`shadow_active`, cleared here once listed, so
 * no flag outlives its bounce), into lists whose counts the host zeroed before this launch. A work group counts
 * its slots of each kind in local memory and takes their places in each list with one global atomic, so the
 * counters see one atomic per group, not one per path, and a group's slots stay together in the list. */
__kernel void gather_work_lists(__global const int *active, __global int *shadow_active, int slot_count,
                                __global int *live, __global int *live_count, __global int *shadow_list,
                                __global int *shadow_count)
{
    __local int group_live, group_shadow, first_live, first_shadow;
    int i = get_global_id(0);
    if (get_local_id(0) == 0) group_live = group_shadow = 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    bool is_live = i < slot_count && active[i];
    bool has_shadow = i < slot_count && shadow_active[i];
    int live_place = is_live ? atomic_inc(&group_live) : 0;
    int shadow_place = has_shadow ? atomic_inc(&group_shadow) : 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    if (get_local_id(0) == 0) {
        first_live = atomic_add(live_count, group_live);
        first_shadow = atomic_add(shadow_count, group_shadow);
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    if (is_live) live[first_live + live_place] = i;
    if (has_shadow) {
        shadow_list[first_shadow + shadow_place] = i;
        shadow_active[i] = 0;
    }
}

#endif
