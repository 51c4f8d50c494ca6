"""Light Paths settings (per-kind bounce limits, direct/indirect clamping) against Cycles, set the same way in
both engines on the same scene."""

from . import compare, scenes


def light_path_renders(configure_cycles, configure_clrt, samples=128):
    scene = scenes.box_with_area_light(40, 40)
    renders = []
    for engine in ("CLRT", "CYCLES"):
        for seed in (1, 2):
            scenes.configure(scene, engine, samples, seed, bounces=6)
            (configure_clrt if engine == "CLRT" else configure_cycles)(scene)
            renders.append(scenes.render_configured(scene))
    return renders


def test_diffuse_bounce_limit_matches_cycles(fresh):
    """Total 6 but Diffuse 1 in a closed diffuse box: Cycles and CLRT stop diffuse paths at the same vertex (the
    box is noticeably darker than with 6 diffuse bounces, so a miscount shows as a mean difference)."""
    def cycles(scene):
        scene.cycles.diffuse_bounces = 1

    def clrt(scene):
        scene.clrt.diffuse_bounces = 1

    compare.compare(*light_path_renders(cycles, clrt), "diffuse bounces 1 of 6")


def test_indirect_clamp_matches_cycles(fresh):
    """Clamp Indirect 0.05 (far below the box's indirect light per sample) darkens the box's indirect light in
    both engines alike: the limit applies to each contribution's component sum, after the first bounce."""
    def cycles(scene):
        scene.cycles.sample_clamp_indirect = 0.05

    def clrt(scene):
        scene.clrt.sample_clamp_indirect = 0.05

    compare.compare(*light_path_renders(cycles, clrt), "clamp indirect 0.05")
