"""OpenCL work left running in the background (a kernel build after Esc) is waited for at exit: a process that
quit while the driver's compiler ran aborted Blender (issue 32: SIGINT during the kernel load, "terminate called
without an active exception", rc -6, 3 of 8 tries). Through the real Blender this needs tests/cli (the chroot
Blender); here a Python process renders, is cancelled as soon as its cold kernel build starts, and exits."""

import os
import subprocess
import sys
import textwrap

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {root!r})
    from addon.core import RenderSettings, get_device, point_light, session
    from tests.core.test_physics import plane_scene

    class CancelAtKernels(session.FrameHost):
        phases = []
        def phase(self, name):
            self.phases.append(name)
        def cancelled(self):
            return "kernels" in self.phases

    settings = RenderSettings(width=8, height=8, samples=1, seed=1)
    report = session.render_frame(plane_scene([point_light((0, 0, 2), 5.0)]), settings, [settings.window()], ["Combined"], get_device(),
                                  CancelAtKernels())
    print("render returned, prepared:", report.prepared, flush=True)
""")


def test_exit_waits_for_a_kernel_build_left_running_by_esc(tmp_path):
    """Both caches fresh (CLRT's and PoCL's own), so the build is cold (seconds): the render returns as soon as
    the kernel phase begins, the script ends, and the process waits for the build, which stores its binary in
    the cache before the process exits with rc 0. Without the wait the build dies with the process: no binary."""
    cache = tmp_path / "clrt"
    env = dict(os.environ, CLRT_CACHE_DIR=str(cache), POCL_CACHE_DIR=str(tmp_path / "pocl"))
    out = subprocess.run([sys.executable, "-c", SCRIPT.format(root=ROOT)], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "render returned, prepared: False" in out.stdout
    assert "waiting for OpenCL work under way to finish before exiting (clrt-prepare)" in out.stdout, out.stdout
    assert len(list(cache.glob("*.bin"))) == 1, list(cache.iterdir()) if cache.exists() else "no cache folder"
