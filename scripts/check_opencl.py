"""Whether this machine has an OpenCL device whose compiler builds a kernel; exit status 0 if so, 1 if not.

Prints one line per device: `ok` or the reason its build failed. setup.sh runs it to notice a PoCL that cannot
compile for this CPU: the PoCL wheel pinned in requirements.txt (3.0, on LLVM 14) does not know CPUs newer than
LLVM 14 (AMD Zen 5 is reported as 'generic', and its build fails with "unknown target CPU 'generic'")."""
import sys

SOURCE = "__kernel void probe(__global float *a) { a[get_global_id(0)] = sqrt((float)get_global_id(0)); }"


def main():
    try:
        import pyopencl as cl
        platforms = cl.get_platforms()
    except Exception as exc:  # no pyopencl, or the ICD loader finds no platform
        print(f"no OpenCL platform: {exc}")
        return 1
    usable = 0
    for platform in platforms:
        for device in platform.get_devices():
            label = f"{device.name.strip()} ({platform.version.strip()})"
            try:
                context = cl.Context([device])
                cl.Program(context, SOURCE).build()
            except Exception as exc:
                reason = " ".join(str(exc).split())
                print(f"build fails: {label}: {reason[:300]}")
                continue
            usable += 1
            print(f"ok: {label}")
    return 0 if usable else 1


if __name__ == "__main__":
    sys.exit(main())
