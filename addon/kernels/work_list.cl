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

HOT_INLINE void append_slot(__global int *list, __global int *count, int slot)
{
    list[atomic_inc(count)] = slot;
}

/* The live paths' slots (active flags set by the camera and shade kernels) into `live`, whose count the host
 * zeroed before this launch. A work group counts its live slots in local memory and takes their places in the
 * list with one global atomic, so the global counter sees one atomic per group, not one per path. This launch
 * also empties the shadow-ray list, which the next shade fills: nothing reads it between the two. */
__kernel void gather_live_paths(__global const int *active, int slot_count, __global int *live,
                                __global int *live_count, __global int *shadow_count)
{
    __local int group_live, group_first;
    int i = get_global_id(0);
    if (i == 0) *shadow_count = 0;
    if (get_local_id(0) == 0) group_live = 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    bool is_live = i < slot_count && active[i];
    int place = is_live ? atomic_inc(&group_live) : 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    if (get_local_id(0) == 0) group_first = atomic_add(live_count, group_live);
    barrier(CLK_LOCAL_MEM_FENCE);
    if (is_live) live[group_first + place] = i;
}

#endif
