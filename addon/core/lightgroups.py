"""Light Groups (the view layer's, core/passes.py: slot k the k-th group, at most MAX_LIGHTGROUPS): the group of a
light, an instance's emission and the world reach the device as group + 1 (0: in no group) in bits of their
flags: a light record's type word (LIGHT_LIGHTGROUP_SHIFT), an instance's visibility flags
(INSTANCE_LIGHTGROUP_SHIFT), and from them every light-distribution entry's kind word (EMITTER_LIGHTGROUP_SHIFT,
core/light_sampling.py); the world's is RenderParams.world_lightgroup. Scenes without groups keep every bit 0."""

import numpy as np

from . import gpu_types as gt

NO_GROUP = -1


def group_bits(group, shift):
    """The flag bits holding Light Group slot `group` (NO_GROUP or an out-of-range slot: 0, no group)."""
    group = np.asarray(group, np.int64)
    valid = (group >= 0) & (group < gt.MAX_LIGHTGROUPS)
    return np.where(valid, (group + 1) << shift, 0).astype(np.int32)


def group_of(bits, shift):
    """The Light Group slot held in flag bits at `shift` (NO_GROUP: none)."""
    return ((np.asarray(bits, np.int64) >> shift) & gt.LIGHTGROUP_BITS).astype(np.int32) - 1


def light_in_group(record, group):
    """The light record (gpu_types.LIGHT) in Light Group slot `group` (NO_GROUP: in none)."""
    rec = np.array(record, dtype=gt.LIGHT)
    bits = rec["position"][..., 3:4].view(np.int32)
    mask = gt.LIGHTGROUP_BITS << gt.LIGHT_LIGHTGROUP_SHIFT
    bits[...] = (bits & ~mask) | group_bits(group, gt.LIGHT_LIGHTGROUP_SHIFT)
    return rec


def light_groups(lights):
    """(L,) the Light Group slot of each light record (NO_GROUP: none)."""
    return group_of(lights["position"][:, 3].view(np.int32), gt.LIGHT_LIGHTGROUP_SHIFT)


def instance_flag(group):
    """An instance's visibility flag bits (core/scene.py instance_table) for Light Group slot `group`."""
    return int(group_bits(group, gt.INSTANCE_LIGHTGROUP_SHIFT))


def instance_groups(visibility):
    """The Light Group slot of each instance from its visibility flags."""
    return group_of(visibility, gt.INSTANCE_LIGHTGROUP_SHIFT)


INSTANCE_GROUP_MASK = gt.LIGHTGROUP_BITS << gt.INSTANCE_LIGHTGROUP_SHIFT
