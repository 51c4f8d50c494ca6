"""The kernels' program-scope __constant tables, and which of them a build holds.

NVIDIA's compiler refuses a program whose __constant data passes 64 KiB ("File uses too much global constant data"),
whatever the kernels read of it: every table a build defines counts. CLRT's tables together pass that, so the
optional ones are in a build only where the scene needs them (the Thin Film's, the sheen's), and where a build
(Device.program fits every one, the tests' probe programs too) needs more than the device holds the rough glass lobe's energy-compensation tables stay out (its multiple
scattering is then lost, as plain GGX), with a warning. tests/core/test_constant_tables.py checks that every
__constant array of the kernels is listed here with its size, and that every build chosen fits 64 KiB.
"""

from dataclasses import dataclass

# What NVIDIA allows a program (and every OpenCL device at least: CL_DEVICE_MAX_CONSTANT_BUFFER_SIZE >= 64 KiB).
MIN_CONSTANT_BYTES = 64 * 1024
# Room kept for the compiler's own __constant data (literals): NVIDIA counted 4 bytes beyond the tables on 12-25.
MARGIN_BYTES = 1024


@dataclass(frozen=True)
class Table:
    name: str  # the array's name in the kernels
    bytes: int
    feature: str = ""  # the CLRT_FEATURE_* define that holds it ("" for every build)


TABLES = (
    Table("GGX_E", 4 * 1024),
    Table("GGX_EAVG", 4 * 32),
    Table("GGX_LAYER_S", 4 * 4096),
    Table("SOBOL_DIRECTIONS", 4 * 4 * 32),
    Table("svm_cie_1931", 4 * 81 * 3),
    Table("GGX_GLASS_E", 4 * 4096, "CLRT_FEATURE_GLASS_TABLES"),
    Table("GGX_GLASS_EAVG", 4 * 256, "CLRT_FEATURE_GLASS_TABLES"),
    Table("GGX_GLASS_INV_E", 4 * 4096, "CLRT_FEATURE_GLASS_TABLES"),
    Table("GGX_GLASS_INV_EAVG", 4 * 256, "CLRT_FEATURE_GLASS_TABLES"),
    Table("THIN_FILM_TABLE", 4 * 3072, "CLRT_FEATURE_THIN_FILM"),
    Table("SHEEN_LTC_A", 4 * 1024, "CLRT_FEATURE_SHEEN"),
    Table("SHEEN_LTC_B", 4 * 1024, "CLRT_FEATURE_SHEEN"),
    Table("SHEEN_LTC_ALBEDO", 4 * 1024, "CLRT_FEATURE_SHEEN"),
)


def constant_bytes(defines):
    """The __constant bytes of the tables a build with these -D defines holds (a feature missing from defines is
    on, as kernels/types.h defaults it)."""
    return sum(t.bytes for t in TABLES if not t.feature or int(defines.get(t.feature, 1)))


def fit_tables(defines, budget=MIN_CONSTANT_BYTES):
    """The defines with CLRT_FEATURE_GLASS_TABLES chosen, and a warning (or None): the glass tables stay in (unless the
    defines leave them out already) where the build then fits the device's `budget` of __constant bytes (less
    MARGIN_BYTES). Device.program fits every build so."""
    out = dict(defines)
    out.setdefault("CLRT_FEATURE_GLASS_TABLES", 1)
    if not int(out["CLRT_FEATURE_GLASS_TABLES"]) or constant_bytes(out) <= budget - MARGIN_BYTES:
        return out, None
    out["CLRT_FEATURE_GLASS_TABLES"] = 0
    kept = [t.feature[len("CLRT_FEATURE_"):].lower().replace("_", " ") for t in TABLES
            if t.feature not in ("", "CLRT_FEATURE_GLASS_TABLES") and int(out.get(t.feature, 1))]
    return out, (f"rough glass renders without its multiple-scattering energy on this device: its tables do not fit "
                 f"the device's {budget // 1024} KiB of __constant memory beside the {' and '.join(sorted(set(kept)))} "
                 f"tables this scene needs")
