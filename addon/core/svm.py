"""Shader programs: the instruction stream kernels/svm_run.cl interprets per shading point (format in
kernels/types.h, "Shader programs"), and the encoder that builds one.

A material's node graph becomes a Program: float4 records (headers as int bits, constants and tables inline),
which computes the closure inputs named in its `bindings` (per closure, SVM_INPUT_* -> register) and optionally
the emission. Programs are data: the scene's programs are concatenated into one buffer (pack_programs), so a
changed node value or link changes the buffer only, never the compiled kernels.

The encoder is SSA-like: every instruction returns a Value; `finish()` gives each Value a register, reusing the
register of a value after its last use, and keeps the bound values (the outputs) alive to the end.
"""

from dataclasses import dataclass, field

import numpy as np

from .header_constants import integer_constants


# The opcodes, variants, flags and input slots have one definition, in kernels/types.h (core/header_constants.py).
DEFINES = integer_constants("SVM_")
MAX_AOVS = integer_constants("MAX_AOVS")["MAX_AOVS"]  # the Shader AOV slots (kernels/types.h)
globals().update(DEFINES)  # SVM_MATH_ADD, SVM_GEOM_UV, ... as module constants

MATH_OPS = {k[len("SVM_MATH_"):]: v for k, v in DEFINES.items() if k.startswith("SVM_MATH_")}
VECTOR_MATH_OPS = {k[len("SVM_VECTOR_MATH_"):]: v for k, v in DEFINES.items() if k.startswith("SVM_VECTOR_MATH_")}
BLEND_MODES = {k[len("SVM_BLEND_"):]: v for k, v in DEFINES.items() if k.startswith("SVM_BLEND_")}
INPUTS = {k[len("SVM_INPUT_"):].lower(): v for k, v in DEFINES.items()
          if k.startswith("SVM_INPUT_") and k != "SVM_INPUT_COUNT"}
VECTOR_MATH_VALUE_OPS = {"DOT_PRODUCT", "DISTANCE", "LENGTH"}

RAMP_TABLE_SIZE = 256  # Color Ramp and RGB Curves tables, as Cycles bakes them


class ProgramError(ValueError):
    """A graph that does not fit a program (more live values than SVM_REGISTERS)."""


@dataclass(frozen=True)
class Value:
    """One instruction's result (an SSA name)."""
    id: int


@dataclass
class _Instruction:
    opcode: int
    variant: int
    dst: Value  # None for instructions without a result (SVM_BUMP_OFFSET)
    args: tuple  # Values (or None: SVM_UNBOUND), up to 7
    flags: int = 0
    records: np.ndarray = None  # (K, 4) float32 data after the header (K goes in w unless flags are given)
    count_in_w: bool = False
    extra_args: tuple = ()  # texture opcodes: up to 16 more input Values, their registers in record 0's bytes


@dataclass
class Program:
    """An encoded program: records (K, 4) float32 (header fields are int bits), and where its results are."""
    records: np.ndarray
    bindings: dict = field(default_factory=dict)  # closure index -> {input name: register}
    emission: int = -1  # register of the emission (rgb), -1: the material's constant emission
    registers: dict = field(default_factory=dict)  # Value -> register of the values finish(keep=...) kept (tests)
    # Shader AOVs: AOV slot (core/passes.py, the view layer's AOV k) -> register of the value its AOV Output node
    # writes there (rgb; a Value AOV's value in x)
    aovs: dict = field(default_factory=dict)

    def aov_registers(self):
        """Material.info.z for this program: byte k the register of AOV slot k, SVM_UNBOUND where none."""
        return aov_registers(self.aovs)

    def closure_inputs(self, closure_index):
        """The SVM_INPUT_COUNT register bytes of one closure's inputs, packed as int32s: the first 4 are
        Closure.inputs (inputs 0-15), the next 4 Closure.inputs_hi (16-31)."""
        regs = np.full(DEFINES["SVM_INPUT_COUNT"], DEFINES["SVM_UNBOUND"], np.uint8)
        for name, reg in self.bindings.get(closure_index, {}).items():
            regs[INPUTS[name]] = reg
        return regs.view(np.int32)

    def to_json(self):
        return {"records": self.records.view(np.int32).ravel().tolist(),
                "bindings": {str(k): v for k, v in self.bindings.items()}, "emission": self.emission,
                "aovs": {str(k): v for k, v in self.aovs.items()}}

    @classmethod
    def from_json(cls, data):
        records = np.asarray(data["records"], np.int32).view(np.float32).reshape(-1, 4)
        return cls(records, {int(k): dict(v) for k, v in data["bindings"].items()}, int(data["emission"]),
                   aovs={int(k): int(v) for k, v in data.get("aovs", {}).items()})

    def validate(self, texture_count=None):
        """Raise ValueError when the records are not a well-formed program (what the interpreter would misread)."""
        rec = np.asarray(self.records)
        if rec.ndim != 2 or rec.shape[1] != 4 or rec.dtype != np.float32 or rec.shape[0] < 1:
            raise ValueError("a shader program is a (K, 4) float32 array with at least its SVM_END")
        instruction_opcodes(rec)  # raises when the headers run past the end
        for regs in self.bindings.values():
            for name, reg in regs.items():
                if name not in INPUTS or not 0 <= reg < DEFINES["SVM_REGISTERS"]:
                    raise ValueError(f"a shader program binds {name!r} to register {reg}")
        if not -1 <= self.emission < DEFINES["SVM_REGISTERS"]:
            raise ValueError(f"a shader program's emission register {self.emission} is out of range")
        for slot, reg in self.aovs.items():
            if not 0 <= slot < MAX_AOVS or not 0 <= reg < DEFINES["SVM_REGISTERS"]:
                raise ValueError(f"a shader program writes AOV slot {slot} from register {reg}")


# Opcodes that read the shading point (SvmContext: position, normals, uv, the ray, the instance, an image at a
# coordinate) or move it (Bump's offsets). A program without any computes one value everywhere, so it can be run
# once on any context (core/constant_programs.py). The texture opcodes read only their registers: they depend on
# the shading point through their Vector, an SVM_GEOMETRY when unlinked.
CONTEXT_OPCODES = frozenset(DEFINES[f"SVM_{name}"] for name in (
    "GEOMETRY", "FRESNEL", "LAYER_WEIGHT", "IMAGE", "BUMP", "BUMP_OFFSET", "NORMAL_MAP"))


def instruction_opcodes(records):
    """The opcode of every instruction of encoded `records`, in order (the k-th is the builder's k-th
    instruction), without the final SVM_END; ValueError when the headers run past the end."""
    rec = np.asarray(records, np.float32)
    ints = rec.view(np.int32)
    ops = []
    pc = 0
    while True:
        if pc >= rec.shape[0]:
            raise ValueError("a shader program runs past its end (no SVM_END)")
        op = int(ints[pc, 0]) & 0xFF
        if op == DEFINES["SVM_END"]:
            return ops
        ops.append(op)
        pc += 1 + _record_count(op, int(ints[pc, 3]))


def _is_texture(op):
    return DEFINES["SVM_TEXTURE_FIRST"] <= op <= DEFINES["SVM_TEXTURE_LAST"]


def _record_count(op, w):
    """How many data records follow a header of opcode `op` with w field `w`."""
    if op == DEFINES["SVM_CONST"]:
        return 1
    if op in (DEFINES["SVM_RAMP"], DEFINES["SVM_CURVES"]) or \
            DEFINES["SVM_TEXTURE_FIRST"] <= op <= DEFINES["SVM_TEXTURE_LAST"]:
        return w
    return 0


class ProgramBuilder:
    """Builds one Program. Methods return Values; `bind` names the outputs; `finish` encodes."""

    def __init__(self):
        self.instructions = []
        self._next = 0
        self._consts = {}
        self.bindings = {}
        self.emission = None
        self.aovs = {}  # AOV slot -> Value (bind_aov)
        self._preloaded = {}  # Value -> register filled before the program runs (tests' probe kernel)

    def _value(self):
        self._next += 1
        return Value(self._next)

    def emit(self, opcode, variant=0, args=(), flags=0, records=None, result=True, extra_args=()):
        if len(args) > 7 or len(extra_args) > 16:
            raise ProgramError("an instruction has at most 7 register operands (and a texture 16 more)")
        dst = self._value() if result else None
        recs = None if records is None else np.asarray(records, np.float32).reshape(-1, 4)
        count_in_w = opcode == DEFINES["SVM_RAMP"] or opcode == DEFINES["SVM_CURVES"] or \
            DEFINES["SVM_TEXTURE_FIRST"] <= opcode <= DEFINES["SVM_TEXTURE_LAST"]
        if (extra_args or _is_texture(opcode)) and (recs is None or recs.shape[0] < 1):
            raise ProgramError("a texture instruction's extra inputs ride in its first data record: give one")
        self.instructions.append(_Instruction(opcode, variant, dst, tuple(args), flags, recs, count_in_w,
                                              tuple(extra_args)))
        return dst

    # --- convenience -----------------------------------------------------------------------------------------
    def const(self, value):
        """A constant: a float (in every component) or up to 4 components."""
        v = np.zeros(4, np.float32)
        arr = np.atleast_1d(np.asarray(value, np.float32)).ravel()
        if arr.size == 1:
            v[:] = arr[0]
        else:
            v[:arr.size] = arr[:4]
        key = v.tobytes()
        found = self._consts.get(key)
        if found is None:
            found = self._consts[key] = self.emit(DEFINES["SVM_CONST"], records=v)
        return found

    def geometry(self, which):
        return self.emit(DEFINES["SVM_GEOMETRY"], DEFINES[f"SVM_GEOM_{which.upper()}"])

    def attribute(self, channel, output, missing_alpha=1.0, instance=False):
        """Named attribute channel `channel` (SceneArrays.corner_attributes; with `instance`, of
        SceneArrays.instance_attributes) at the hit: output "vector" (Color or Vector), "fac" or "alpha";
        `missing_alpha` 1 (Attribute node) or 0 (Color Attribute node) is what Alpha reads on a mesh without the
        attribute."""
        variant = (int(channel) << DEFINES["SVM_ATTRIBUTE_CHANNEL_SHIFT"]) | \
            DEFINES[f"SVM_ATTRIBUTE_OUT_{output.upper()}"] | \
            (DEFINES["SVM_ATTRIBUTE_MISSING_ALPHA_ZERO"] if missing_alpha == 0 else 0) | \
            (DEFINES["SVM_ATTRIBUTE_INSTANCE"] if instance else 0)
        return self.emit(DEFINES["SVM_ATTRIBUTE"], variant)

    def math(self, op, a, b=None, c=None, clamp=False):
        return self.emit(DEFINES["SVM_MATH"], MATH_OPS[op], (a, b, c), DEFINES["SVM_FLAG_CLAMP"] if clamp else 0)

    def convert(self, kind, v):
        return self.emit(DEFINES["SVM_CONVERT"], DEFINES[f"SVM_CONVERT_{kind.upper()}"], (v,))

    def preloaded(self, register):
        """A value the caller puts in `register` before the program runs (the probe kernel's inputs)."""
        v = self._value()
        self._preloaded[v] = register
        return v

    def bind(self, closure_index, input_name, value):
        if input_name not in INPUTS:
            raise KeyError(input_name)
        self.bindings.setdefault(closure_index, {})[input_name] = value

    def bind_emission(self, value):
        self.emission = value

    def bind_aov(self, slot, value):
        """The value an AOV Output node writes to AOV slot `slot` (at a camera ray's hit)."""
        self.aovs[int(slot)] = value

    @property
    def empty(self):
        return not self.bindings and self.emission is None and not self.aovs

    # --- encoding --------------------------------------------------------------------------------------------
    def finish(self, keep=()):
        """The Program: registers allocated (a value's register is free after its last reader), headers packed.
        `keep`: further values to keep to the end; `Program.registers` then tells where they are."""
        pinned = {v for regs in self.bindings.values() for v in regs.values()} | set(keep)
        if self.emission is not None:
            pinned.add(self.emission)
        pinned |= set(self.aovs.values())
        last_use = {}
        for k, ins in enumerate(self.instructions):
            for a in ins.args + ins.extra_args:
                if a is not None:
                    last_use[a] = k
        n_regs = DEFINES["SVM_REGISTERS"]
        where = dict(self._preloaded)
        pinned |= set(self._preloaded)
        free = [r for r in range(n_regs - 1, -1, -1) if r not in where.values()]
        out = []
        for k, ins in enumerate(self.instructions):
            regs = []
            for a in ins.args + ins.extra_args:
                if a is None:
                    regs.append(DEFINES["SVM_UNBOUND"])
                else:
                    if a not in where:
                        raise ProgramError("an instruction reads a value before it is computed")
                    regs.append(where[a])
            extra = regs[len(ins.args):]
            regs = regs[:len(ins.args)]
            for a in set(a for a in ins.args + ins.extra_args if a is not None):
                if last_use.get(a) == k and a not in pinned:
                    free.append(where[a])
            dst = DEFINES["SVM_UNBOUND"]
            if ins.dst is not None:
                if ins.dst not in last_use and ins.dst not in pinned:
                    dst = n_regs - 1 if not free else free[-1]  # never read: any register will do
                else:
                    if not free:
                        raise ProgramError(f"the graph needs more than {n_regs} live values")
                    dst = free.pop()
                    where[ins.dst] = dst
            regs += [DEFINES["SVM_UNBOUND"]] * (7 - len(regs))
            header = np.zeros(4, np.int32)
            header[0] = (ins.opcode & 0xFF) | (ins.variant << 8)
            header[1] = int(np.array([dst, *regs[:3]], np.uint8).view(np.int32)[0])
            header[2] = int(np.array([*regs[3:7], DEFINES["SVM_UNBOUND"]][:4], np.uint8).view(np.int32)[0])
            recs = ins.records if ins.records is not None else np.zeros((0, 4), np.float32)
            if ins.extra_args or _is_texture(ins.opcode):  # record 0: the extra inputs, SVM_UNBOUND when none
                recs = recs.copy()
                recs[0] = np.array(extra + [DEFINES["SVM_UNBOUND"]] * (16 - len(extra)), np.uint8).view(np.float32)
            header[3] = recs.shape[0] if ins.count_in_w else ins.flags
            out.append(header.view(np.float32)[None, :])
            if recs.shape[0]:
                out.append(recs)
        out.append(np.zeros((1, 4), np.float32))  # SVM_END
        records = np.concatenate(out).astype(np.float32)
        bindings = {c: {name: where[v] for name, v in regs.items()} for c, regs in self.bindings.items()}
        emission = where[self.emission] if self.emission is not None else -1
        return Program(records, bindings, emission, {v: where[v] for v in keep},
                       {slot: where[v] for slot, v in self.aovs.items()})


def aov_registers(aovs):
    """Material.info.z from {AOV slot: register}: byte k (little-endian) the register of slot k, SVM_UNBOUND for
    the slots not written (every byte for a material without AOVs)."""
    regs = np.full(4, DEFINES["SVM_UNBOUND"], np.uint8)
    for slot, reg in aovs.items():
        regs[slot] = reg
    return int(regs.view(np.int32)[0])


def pack_programs(programs):
    """(one (K, 4) float32 buffer, per-material start record or -1) for a list of Programs or None."""
    parts = [np.zeros((1, 4), np.float32)]  # record 0: an SVM_END, so the buffer is never empty
    starts = np.full(len(programs), -1, np.int32)
    offset = 1
    for m, program in enumerate(programs):
        if program is None:
            continue
        starts[m] = offset
        parts.append(program.records)
        offset += program.records.shape[0]
    return np.concatenate(parts), starts
