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
#include "pocl_builtins.cl"
#include "kernel_interface.h" /* generated: the kernels' parameters (core/kernel_interface.py) */

/* The list position a work item serves. On a GPU, the work item's own index: the live lanes fill the first
 * warps. PoCL's pthread driver deals a launch's work groups to its threads in order, each thread taking a chunk
 * of up to 32 x threads consecutive groups (64 groups, 4096 work items, on two threads), so a list shorter than a
 * chunk would run on one thread while the others take the chunks of lanes that exit at once: on 2 cores a third
 * of the CPU idled. There the first
 * 2^k groups take the list's blocks in bit-reversed order (any prefix of the list is spread evenly over the
 * launch, so every chunk holds its share), the groups past 2^k keep their own blocks. A group's lanes stay one
 * contiguous block of the list. */
HOT_INLINE int work_list_position(void)
{
#ifdef CLRT_POCL
    uint groups = (uint)get_num_groups(0), group = (uint)get_group_id(0);
    uint bits = 31u - clz(groups); /* 2^bits <= groups */
    if (bits > 0u && group < (1u << bits)) {
        uint r = group;
        r = ((r >> 1) & 0x55555555u) | ((r & 0x55555555u) << 1);
        r = ((r >> 2) & 0x33333333u) | ((r & 0x33333333u) << 2);
        r = ((r >> 4) & 0x0F0F0F0Fu) | ((r & 0x0F0F0F0Fu) << 4);
        r = ((r >> 8) & 0x00FF00FFu) | ((r & 0x00FF00FFu) << 8);
        r = (r >> 16) | (r << 16);
        group = r >> (32u - bits);
    }
    return (int)(group * (uint)get_local_size(0) + (uint)get_local_id(0));
#else
    return get_global_id(0);
#endif
}

/* The slot this work item serves, or -1 (the list is shorter: return). */
HOT_INLINE int work_item_slot(__global const int *list, __global const int *count)
{
    int j = work_list_position();
    return j < *count ? list[j] : -1;
}

/* After the camera rays or a shade: the slots of the live paths (`active`, which the camera sets and shade
 * clears when a path ends) and of the shadow rays shade wrote (`shadow_active`, cleared here once listed, so
 * no flag outlives its bounce), into lists whose counts the host zeroed before this launch. After the camera
 * rays (`from_list` 0) every slot is looked at; after a shade only the slots of the list that shade served
 * (`served`, `served_count`: the only paths that can still be live or have written a shadow ray), so the gather's
 * cost follows the live paths, not the slots. A work group counts its slots of each kind in local memory and
 * takes their places in each list with one global atomic, so the counters see one atomic per group, not one per
 * path, and a group's slots stay together in the list. */
__kernel void gather_work_lists(GATHER_WORK_LISTS_PARAMS)
{
    __local int group_live, group_shadow, first_live, first_shadow;
    int i = from_list ? work_item_slot(served, served_count)
                      : ((int)get_global_id(0) < slot_count ? (int)get_global_id(0) : -1);
    if (get_local_id(0) == 0) group_live = group_shadow = 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    bool is_live = i >= 0 && active[i];
    bool has_shadow = i >= 0 && shadow_active[i];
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
