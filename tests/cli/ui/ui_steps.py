"""What the UI drivers of tests/cli share (each runs inside Blender's UI through `--python`): a result dict written
to OUT/result.json after every step, log lines with a time stamp, and a bpy.app.timers loop that advances a
generator of steps (each yields the seconds until the next) and quits Blender after the last one or an error."""

import json
import os
import time
import traceback

import bpy


class Recorder:
    """The driver's OUT/result.json and log: `prefix` marks its lines in Blender's output."""

    def __init__(self, out, prefix, result):
        self.out, self.prefix, self.result = out, prefix, result
        result.setdefault("log", [])

    def log(self, message):
        self.result["log"].append(f"{time.monotonic():.2f} {message}")
        print(f"{self.prefix}:", message, flush=True)

    def save(self):
        with open(os.path.join(self.out, "result.json"), "w") as f:
            json.dump(self.result, f, indent=1)


def run_steps(steps, recorder, first_interval=1.0):
    """Advance the generator `steps` from Blender's timer: each step yields the delay before the next; the result
    is saved after each; an exception is recorded as result["error"]; Blender quits after the last step."""

    def advance():
        try:
            delay = next(steps)
        except StopIteration:
            delay = None
        except Exception:
            recorder.result["error"] = traceback.format_exc()
            recorder.log("failed: " + recorder.result["error"])
            delay = None
        recorder.save()
        if delay is None:
            bpy.ops.wm.quit_blender()
        return delay

    bpy.app.timers.register(advance, first_interval=first_interval)
