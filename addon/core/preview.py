"""Material, world and light previews (the data-block thumbnails and the Properties editor's Preview panel),
without Blender.

Blender renders a preview in a job thread of its own, with the small scene of its preview file (a sphere or other
shape, its floor, lights and world). A preview is small and must be quick, so it takes PREVIEW_SAMPLES samples
and never waits for a cold kernel build: it renders on a Device of the viewport's pool (core/viewport.py POOL: a
context of its own, so its kernel objects are nobody else's) set to `cached_only`, where a program that is not in
memory or the disk cache raises KernelNotCached instead of compiling. The preview then renders nothing (Blender
keeps what the thumbnail showed), and every program the preview scene needs is compiled in a background thread
(it builds the scene's Renderer and drops it), which holds the Device until it is done; `builds_finished()`
then counts up, and the Blender layer asks for the previews again. Only one such build runs at a time; a preview
asked for meanwhile renders nothing either. Measured on PoCL here (tests/cli/test_preview.py, 2 shared cores):
the build takes 20-40 s; the first preview after it 12-36 s (the driver's own first launches), later ones 1-5 s.

Preview renders take turns (a lock): the thumbnail job and the Properties editor's preview may run together, and
they share one cache of mesh BVHs (the preview scene's few meshes), apart from the final render's.
"""

import dataclasses
import threading

from . import background
from . import gpu_types as gt
from .blas_cache import BLASCache
from .errors import KernelNotCached, RenderCancelled
from .integrator import Renderer
from .scene_bvh import build_scene_bvh

PREVIEW_SAMPLES = 16  # enough for a 128x128 thumbnail to read its colour; each one is published as it comes

_render_lock = threading.Lock()
_blas = BLASCache()
_build_lock = threading.Lock()
_build = {"thread": None, "finished": 0, "error": None}
_rendered = [0]  # previews rendered (tests read it through renders())


def preview_settings(settings):
    """A preview's RenderSettings: the scene's, with PREVIEW_SAMPLES samples and no adaptive stop or time limit
    (a fixed small count is what keeps it quick), the whole frame, Combined alone."""
    return dataclasses.replace(settings, samples=PREVIEW_SAMPLES, use_adaptive_sampling=False, time_limit=0.0,
                               region=None, passes=(), sample_start=0)


# Blender's preview file: in a thumbnail (an icon render, with a transparent film) the floor gets the FloorHidden
# material, whose alpha is 1 - Is Camera Ray through a Math node (CLRT's shader compiler has no Math node there),
# so that only its reflection and shadow show, as in Cycles. A preview takes the floor out of camera rays instead.
ICON_FLOOR, ICON_FLOOR_MATERIAL = "Floor", "FloorHidden"


def hide_icon_floor(scene):
    """`scene` (SceneArrays) with Blender's preview floor invisible to camera rays (still seen in reflections and
    casting shadows), for a thumbnail."""
    names = getattr(scene, "object_names", None) or []
    rows = [i for i, name in enumerate(names) if name == ICON_FLOOR]
    if not rows or scene.instances is None:
        return scene
    instances = scene.instances.copy()
    instances["visibility"][rows] &= ~gt.INSTANCE_VISIBLE_CAMERA
    return dataclasses.replace(scene, instances=instances)


def builds_finished():
    """How many background kernel builds have ended (successfully or not)."""
    return _build["finished"]


def renders():
    """How many previews have been rendered (to their end or until stopped, with at least one sample)."""
    return _rendered[0]


def rendering():
    """Whether a preview is being rendered (or its scene's BVH built)."""
    return _render_lock.locked()


def building():
    """Whether a background kernel build is under way."""
    thread = _build["thread"]
    return thread is not None and thread.is_alive()


def last_build_error():
    """The message of the last background build that failed, or None."""
    return _build["error"]


def build_in_background(build, device, give_back):
    """Run `build()` (KernelNotCached.build) in a background thread that owns `device` until it is done. False
    when a build is already under way (the caller then gives the device back itself)."""
    with _build_lock:
        if building():
            return False

        def work():
            try:
                device.cached_only = False
                build()
                _build["error"] = None
            except Exception as exc:  # a compile error shows in the next final render; here it is only kept
                _build["error"] = str(exc) or type(exc).__name__
            finally:
                if give_back is not None:
                    give_back(device)
                _build["finished"] += 1

        _build["thread"] = background.start(work, "clrt-preview-build")
        return True


def render_preview(scene, settings, device, give_back=None, on_sample=None, should_stop=None):
    """Render the preview `scene` (SceneArrays) with `settings` (already preview_settings) on `device`, which the
    caller holds alone and hands over: it goes back through `give_back(device)` when the preview is done, or when
    the background build it started ends. `on_sample(done, total, film)` as Renderer.render's.

    Returns the Film, or None when the kernels were not cached (a background build then compiles them, unless
    one is already under way) or the preview was stopped before its first sample."""
    handed_over = False
    try:
        with _render_lock:
            normalized = scene.normalized()

            def progress(level, active):
                if should_stop is not None and should_stop():
                    raise RenderCancelled("preview BVH build")

            _blas.begin()
            bvh = build_scene_bvh(normalized, blas_for=_blas.source(progress))
            _blas.finish()
            device.cached_only = True
            try:
                renderer = Renderer(normalized, device, bvh=bvh)
            except KernelNotCached:
                # The build makes the whole Renderer (then drops it): every program this scene needs is compiled
                # and cached in one go, not one missing program per preview request.
                def build():
                    Renderer(normalized, device, bvh=bvh)

                handed_over = build_in_background(build, device, give_back)
                return None
            finally:
                device.cached_only = False
            film = renderer.render(settings, on_sample, should_stop)
            _rendered[0] += 1
            return film
    except RenderCancelled:
        return None
    finally:
        if not handed_over and give_back is not None:
            give_back(device)
