"""Worker threads that run OpenCL work (kernel builds, uploads, samples) and may outlive the render that started
them: Esc or SIGINT returns at once, and a build or a sample under way finishes in the background.

They are daemon threads, so that they never keep a process alive on their own; but a process must not exit while
one of them is inside the driver. Blender's first Ctrl-C breaks the render like Esc and then quits: Python
finalises and the C runtime runs its exit handlers and static destructors while the thread is still in the
driver's compiler (PoCL's LLVM), which aborted Blender ("terminate called without an active exception", rc -6) in
3 of 8 tries. So every such thread starts here, and at exit (atexit, which Blender's Python finalisation runs)
the process waits for the ones still running, up to EXIT_WAIT seconds each, saying so.
"""

import atexit
import threading
import weakref

EXIT_WAIT = 300.0  # seconds: longer than the slowest cold kernel build measured (about 42 s on NVIDIA)

_running = weakref.WeakSet()
_lock = threading.Lock()


def start(target, name, args=()):
    """Start `target(*args)` in a daemon thread that the process waits for at exit; returns the thread."""
    thread = threading.Thread(target=target, args=args, name=name, daemon=True)
    with _lock:
        _running.add(thread)
    thread.start()
    return thread


def wait_for_all(timeout=EXIT_WAIT):
    """Join every thread started here that is still running (each up to `timeout` seconds)."""
    with _lock:
        alive = [t for t in _running if t.is_alive()]
    if alive:
        names = ", ".join(sorted(t.name for t in alive))
        print(f"CLRT: waiting for OpenCL work under way to finish before exiting ({names})", flush=True)
    for thread in alive:
        thread.join(timeout)


atexit.register(wait_for_all)
