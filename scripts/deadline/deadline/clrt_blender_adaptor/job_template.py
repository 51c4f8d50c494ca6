"""`clrt-blender-openjd template`: the job template the adaptor's package ships (its submitter's
default_blender_template.yaml), read from the installed package, with `clrt` among its render engines and its
actions calling `clrt-blender-openjd`. Everything else (parameters, daemon start/run/stop, embedded init and run
data) is the stock template's."""

from __future__ import annotations

import argparse
import os
import sys

import yaml

from .engines import ENGINE

STOCK_TEMPLATE = os.path.join("deadline", "blender_submitter", "addons", "deadline_cloud_blender_submitter",
                              "default_blender_template.yaml")
STOCK_COMMAND = "blender-openjd"
COMMAND = "clrt-blender-openjd"
GPU_DEVICE_NOTE = (" With clrt: NONE keeps the worker's $CLRT_DEVICE (else CLRT's default devices), a Cycles device"
                   " type picks its vendor's OpenCL platform, anything else is a CLRT device spec (0, 0,1, all).")


def stock_template_path() -> str:
    for folder in sys.path:  # as the stock adaptor finds its Blender client
        path = os.path.join(folder or ".", STOCK_TEMPLATE)
        if os.path.isfile(path):
            return path
    raise FileNotFoundError(f"{STOCK_TEMPLATE} is in no folder of sys.path: is deadline-cloud-for-blender "
                            "installed?")


def _replace_command(node, command: str):
    if isinstance(node, dict):
        return {k: (command if k == "command" and v == STOCK_COMMAND else _replace_command(v, command))
                for k, v in node.items()}
    if isinstance(node, list):
        return [_replace_command(v, command) for v in node]
    return node


def clrt_template(command: str = COMMAND, default_engine: str | None = None) -> dict:
    with open(stock_template_path(), encoding="utf-8") as f:
        template = yaml.safe_load(f)
    template = _replace_command(template, command)
    params = {p["name"]: p for p in template["parameterDefinitions"]}
    engine = params["RenderEngine"]
    if ENGINE not in engine["allowedValues"]:
        engine["allowedValues"].append(ENGINE)
    if default_engine:
        engine["default"] = default_engine
    gpu = params["GPUDevice"]
    gpu["description"] = gpu.get("description", "") + GPU_DEVICE_NOTE
    return template


class _TemplateDumper(yaml.SafeDumper):
    """Multi-line strings (the embedded init and run data) as block literals, as the stock template writes them."""


_TemplateDumper.add_representer(str, lambda dumper, value: dumper.represent_scalar(
    "tag:yaml.org,2002:str", value, style="|" if "\n" in value else None))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog=f"{COMMAND} template", description=__doc__)
    parser.add_argument("--command", default=COMMAND, help=f"the adaptor command the actions run (default {COMMAND})")
    parser.add_argument("--default-engine", choices=["eevee", "workbench", "cycles", ENGINE],
                        help="RenderEngine's default (the stock template's is cycles)")
    args = parser.parse_args(argv)
    yaml.dump(clrt_template(args.command, args.default_engine), sys.stdout, Dumper=_TemplateDumper, sort_keys=False,
              width=120)
    return 0
