"""How the host launches CLRT's kernels: the work-group size, the rounded global size, and the traversal stack
sizes a program is compiled for. Shared by the integrator and the ray-query tracer."""

LOCAL_SIZE = 64
STACK_ROUNDING = 8  # stack sizes are rounded up so that scenes of similar depth share one compiled program


def round_up(n, multiple):
    return ((int(n) + multiple - 1) // multiple) * multiple


def program_defines(scene_bvh, shader_programs=True, motion=None, volumes=False, subsurface=False, sheen=False,
                    coat_normal=False, thin_film=False):
    """The -D defines a program is built with: both traversal stack sizes (mesh BVHs and the top level), from the
    real depths, rounded up; and CLRT_FEATURE_SVM 0 where no material or world of the scene has a shader program
    (`shader_programs` False), which leaves the interpreter out of the build (kernels/types.h); CLRT_FEATURE_MOTION
    1 where something moves over the shutter (`motion`; None: where the SceneBVH has moving instances), else 0,
    which leaves motion blur's code out (kernels/types.h); CLRT_FEATURE_VOLUME 1 only where the scene has a World
    or material Volume (`volumes`), so a surface-only build is unchanged; CLRT_FEATURE_SUBSURFACE 1 only where a
    closure has a Subsurface Weight (`subsurface`: kernels/subsurface.cl), likewise; CLRT_FEATURE_ROUND 1 only
    where an instance holds round primitives (point clouds, curves: SceneBVH.has_round), likewise; CLRT_FEATURE_SHEEN 1 only where a closure has a sheen
    lobe (`sheen`: SceneArrays.has_sheen), and CLRT_FEATURE_COAT_NORMAL 1 only where a program computes a Coat
    Normal (`coat_normal`: SceneArrays.has_coat_normal), likewise; CLRT_FEATURE_THIN_FILM 1 only where a closure
    may have a Thin Film (`thin_film`: SceneArrays.has_thin_film), which keeps its table out of other builds
    (core/constant_tables.py)."""
    if motion is None:
        motion = scene_bvh_moves(scene_bvh)
    return {"BVH_STACK_SIZE": round_up(scene_bvh.blas_stack_size, STACK_ROUNDING),
            "TLAS_STACK_SIZE": round_up(scene_bvh.tlas_stack_size, STACK_ROUNDING),
            "CLRT_FEATURE_SVM": int(bool(shader_programs)), "CLRT_FEATURE_MOTION": int(bool(motion)),
            "CLRT_FEATURE_VOLUME": int(bool(volumes)), "CLRT_FEATURE_SUBSURFACE": int(bool(subsurface)),
            "CLRT_FEATURE_ROUND": int(bool(getattr(scene_bvh, "has_round", False))),
            "CLRT_FEATURE_SHEEN": int(bool(sheen)), "CLRT_FEATURE_COAT_NORMAL": int(bool(coat_normal)),
            "CLRT_FEATURE_THIN_FILM": int(bool(thin_film))}


def scene_bvh_moves(scene_bvh):
    """Whether a SceneBVH has moving instances (motion records past the placeholder row)."""
    records = getattr(scene_bvh, "motion", None)
    return records is not None and records.shape[0] > 1


def program_for(device, scene_bvh, shader_programs=True, motion=None, volumes=False, subsurface=False, sheen=False,
                coat_normal=False, thin_film=False, notes=None):
    """The kernel program whose fixed traversal stacks fit `scene_bvh` (core.scene_bvh.SceneBVH), with the shader
    interpreter or (`shader_programs` False) without; what the device leaves out of it to fit its __constant memory
    (Device.program, core/constant_tables.py) is appended to `notes` (the render report's lines)."""
    program = device.program(program_defines(scene_bvh, shader_programs, motion, volumes, subsurface, sheen,
                                             coat_normal, thin_film))
    if getattr(device, "last_table_note", None) and notes is not None:
        notes.append(device.last_table_note)
    return program


def enqueue(device, kernel, count):
    """Run `kernel` over `count` work items (padded to whole work groups; kernels ignore the padding), with the
    arguments already set on it by name (core/kernel_interface.KernelArgs): the integrator's loop sets only what
    changes between launches, since setting a scalar argument costs PoCL about 8 us of host time."""
    return device.cl.enqueue_nd_range_kernel(device.queue, kernel, (round_up(max(count, 1), LOCAL_SIZE),),
                                             (LOCAL_SIZE,))
