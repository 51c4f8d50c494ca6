"""Blender's compositor Denoise node (OpenImageDenoise) on CLRT renders, with CLRT's Normal and Denoising Albedo
passes as its guides (issue 3).

The scene is scenes.box_with_area_light at 64x64: mostly indirect light, so 8 samples are very noisy. The truth is
independent of the denoiser: a 256-sample CLRT render of the same scene with the compositor off.

Measured here (bpy 5.0.1 from PyPI, whose build has OpenImageDenoise; PoCL on a 2-core Xeon; RMSE over RGB):
  this test (reference seed 7): noisy RMSE 0.1206, denoised 0.0306 -> ratio 0.253; means: reference 0.5872,
  noisy 0.5882, denoised 0.5893 (+0.36% of the reference, +0.19% of its input);
  other seeds: ratio 0.255-0.258; against a 1024-sample reference 0.21 (the 256-sample reference's own RMSE
  to 1024 samples, 0.023, is most of what is left); 4 spp: 0.21, 16 spp: 0.32 (against 256 samples);
  without the Normal and Albedo guides the denoised RMSE is 0.0351 instead of 0.0306 (0.87x).
Tolerances: ratio < 0.45, mean within 3% of the reference and 1.5% of the noisy input, guided RMSE < 0.97 x
unguided. With the Denoise node muted the module fails (ratio 1, guided == unguided), so it cannot pass vacuously.
The whole module takes about 4 s here.
"""

import numpy as np
import pytest

from . import scenes

pytestmark = pytest.mark.blender

SIZE = 64
NOISY_SAMPLES = 8
REFERENCE_SAMPLES = 256
BOUNCES = 4


def _compositor(bpy, scene):
    """Render Layers -> Denoise (Image, Normal, Albedo) -> Group Output, as Blender 5.0 builds it: the compositor
    is a CompositorNodeTree data-block in scene.compositing_node_group (scene.node_tree and the Composite node are
    gone); its first Image output is the composite."""
    tree = bpy.data.node_groups.new("CLRT Denoise", "CompositorNodeTree")
    scene.compositing_node_group = tree
    tree.interface.new_socket("Image", in_out='OUTPUT', socket_type='NodeSocketColor')
    layers = tree.nodes.new("CompositorNodeRLayers")
    layers.scene = scene
    denoise = tree.nodes.new("CompositorNodeDenoise")
    output = tree.nodes.new("NodeGroupOutput")
    enabled = {o.name for o in layers.outputs if o.enabled}
    assert {"Image", "Normal", "Denoising Albedo"} <= enabled, \
        f"CLRT's passes are not offered to the compositor: Render Layers outputs {sorted(enabled)}"
    tree.links.new(layers.outputs["Image"], denoise.inputs["Image"])
    tree.links.new(layers.outputs["Normal"], denoise.inputs["Normal"])
    tree.links.new(layers.outputs["Denoising Albedo"], denoise.inputs["Albedo"])
    tree.links.new(denoise.outputs["Image"], output.inputs["Image"])
    return tree, denoise


def _render(bpy, scene, path, samples, seed, compositing):
    scenes.configure(scene, 'CLRT', samples, seed, BOUNCES)
    scene.render.use_compositing = compositing
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return scenes.read_exr(str(path), keep_layer=True)


def _rmse(a, b):
    return float(np.sqrt(np.mean((a[..., :3] - b[..., :3]) ** 2)))


def _mean(image):
    return float(image[..., :3].mean())


@pytest.fixture(scope="module")
def renders(bpy_clrt, tmp_path_factory):
    bpy = bpy_clrt
    tmp = tmp_path_factory.mktemp("denoise")
    scene = scenes.box_with_area_light(SIZE, SIZE)
    scene.view_layers[0].use_pass_normal = True
    scene.view_layers[0].clrt.use_pass_albedo = True
    scene.render.engine = 'CLRT'  # Render Layers shows only the passes the engine registers
    tree, denoise = _compositor(bpy, scene)
    out = {"reference": _render(bpy, scene, tmp / "reference.exr", REFERENCE_SAMPLES, 7, compositing=False),
           "guided": _render(bpy, scene, tmp / "guided.exr", NOISY_SAMPLES, 1, compositing=True)}
    for link in list(tree.links):
        if link.to_node == denoise and link.to_socket.name in ("Normal", "Albedo"):
            tree.links.remove(link)
    out["unguided"] = _render(bpy, scene, tmp / "unguided.exr", NOISY_SAMPLES, 1, compositing=True)
    return out


def test_passes_the_denoiser_reads(renders):
    """Normal and Denoising Albedo hold the box's known values: the back wall faces the camera (-Y) with albedo
    0.73, the red wall (x = -1) faces +X, the green one (x = +1) faces -X, ceiling -Z, floor +Z."""
    layer = renders["guided"]
    albedo, normal = layer["ViewLayer.Denoising Albedo"], layer["ViewLayer.Normal"]
    assert albedo.shape == normal.shape == (SIZE, SIZE, 3)
    assert np.isfinite(albedo).all() and np.isfinite(normal).all()
    assert albedo.min() >= 0.0 and albedo.max() <= 1.0
    lengths = np.linalg.norm(normal, axis=2)
    assert np.abs(lengths - 1.0).max() < 1e-3, f"normals not unit length: {lengths.min()}..{lengths.max()}"
    mid, last = SIZE // 2, SIZE - 2
    expected = {  # (row from the top, column): (albedo, normal)
        (mid, mid): ((0.73, 0.73, 0.73), (0, -1, 0)),
        (mid, 1): ((0.63, 0.065, 0.05), (1, 0, 0)),
        (mid, last): ((0.14, 0.45, 0.091), (-1, 0, 0)),
        (2, mid): ((0.73, 0.73, 0.73), (0, 0, -1)),
        (last, mid): ((0.73, 0.73, 0.73), (0, 0, 1)),
    }
    for (row, col), (color, direction) in expected.items():
        np.testing.assert_allclose(albedo[row, col], color, atol=2e-3, err_msg=f"albedo at {(row, col)}")
        np.testing.assert_allclose(normal[row, col], direction, atol=2e-3, err_msg=f"normal at {(row, col)}")


def test_denoise_node_removes_noise_and_keeps_brightness(renders):
    reference = renders["reference"]["ViewLayer.Combined"]
    noisy = renders["guided"]["ViewLayer.Combined"]
    denoised = renders["guided"]["Composite.Combined"]
    assert denoised.shape == noisy.shape == (SIZE, SIZE, 4)
    assert np.isfinite(denoised).all()
    change = _rmse(denoised, noisy)
    assert change > 0.05, (f"the Denoise node barely changed the image (RMSE {change:.4f}): is this bpy build "
                           f"without OpenImageDenoise?")
    e_noisy, e_denoised = _rmse(noisy, reference), _rmse(denoised, reference)
    ratio = e_denoised / e_noisy
    m_ref, m_noisy, m_denoised = _mean(reference), _mean(noisy), _mean(denoised)
    print(f"\ndenoise: RMSE to {REFERENCE_SAMPLES} spp: noisy {e_noisy:.4f}, denoised {e_denoised:.4f}, "
          f"ratio {ratio:.3f}; mean reference {m_ref:.4f}, noisy {m_noisy:.4f}, denoised {m_denoised:.4f}")
    assert ratio < 0.45, f"denoised RMSE {e_denoised:.4f} is {ratio:.2f}x the noisy {e_noisy:.4f} (want < 0.45)"
    assert abs(m_denoised / m_ref - 1) < 0.03, f"denoised mean {m_denoised:.4f} vs reference {m_ref:.4f}"
    assert abs(m_denoised / m_noisy - 1) < 0.015, f"denoised mean {m_denoised:.4f} vs its input {m_noisy:.4f}"
    np.testing.assert_allclose(denoised[..., 3], 1.0, atol=1e-4)  # a closed box: every pixel is covered


def test_normal_and_albedo_guides_are_used(renders):
    """The same noisy render (same seed) denoised with and without CLRT's Normal and Albedo passes: the guided
    result is closer to the reference (measured 0.0306 vs 0.0351 RMSE against 256 samples, 0.87x)."""
    reference = renders["reference"]["ViewLayer.Combined"]
    np.testing.assert_array_equal(renders["guided"]["ViewLayer.Combined"],
                                  renders["unguided"]["ViewLayer.Combined"])  # CLRT is deterministic per seed
    guided = _rmse(renders["guided"]["Composite.Combined"], reference)
    unguided = _rmse(renders["unguided"]["Composite.Combined"], reference)
    print(f"\ndenoise guides: RMSE guided {guided:.4f}, unguided {unguided:.4f}, ratio {guided / unguided:.3f}")
    assert guided < 0.97 * unguided, f"Normal/Albedo guides did not help: {guided:.4f} vs {unguided:.4f} unguided"


# CLRT's own denoiser (Render Properties > Sampling > Denoise: core/denoise.py, OIDN on the CPU) on the same scene.
# Measured here (bpy 5.0.1's OIDN 2.3.3 through ctypes; RMSE over RGB against the 256-sample reference above):
#   noisy 0.0854, denoised 0.0213 -> ratio 0.250 (the compositor's node above, on the same render, today: also
#   0.250); means reference 0.5869, noisy 0.5860, denoised 0.5874 (+0.24% of its input). Tolerances as the node's: ratio < 0.45, mean within 3%
#   of the reference and 1.5% of the noisy input. With use_denoising off the Noisy Image pass is absent and the
#   ratio is 1, so the test cannot pass vacuously.
CYCLES_NAMES = ("denoiser", "denoising_input_passes", "denoising_prefilter", "denoising_quality")


def test_denoise_properties_have_cycles_names_items_and_defaults(bpy_clrt):
    bpy = bpy_clrt
    scene, layer = bpy.context.scene, bpy.context.scene.view_layers[0]
    ours, cycles = scene.clrt.bl_rna.properties, scene.cycles.bl_rna.properties
    # Cycles' denoiser is a dynamic enum (OptiX only with an NVIDIA device) whose default is its item 4
    assert [(i.identifier, i.value) for i in ours["denoiser"].enum_items] == [('OPENIMAGEDENOISE', 4)]
    assert scene.clrt.denoiser == 'OPENIMAGEDENOISE' and scene.cycles.denoiser == 'OPENIMAGEDENOISE'
    for name in CYCLES_NAMES[1:]:
        assert ours[name].default == cycles[name].default, name
    for name in ("denoising_input_passes", "denoising_prefilter", "denoising_quality"):
        assert [(i.identifier, i.value) for i in ours[name].enum_items] == \
            [(i.identifier, i.value) for i in cycles[name].enum_items], name
    assert ours["use_denoising"].default is False and cycles["use_denoising"].default is True  # README says why
    assert layer.clrt.bl_rna.properties["use_denoising"].default is True
    assert layer.cycles.bl_rna.properties["use_denoising"].default is True


VIEWPORT_NAMES = ("use_preview_denoising", "preview_denoiser", "preview_denoising_input_passes",
                  "preview_denoising_prefilter", "preview_denoising_quality", "preview_denoising_start_sample")


def test_viewport_denoise_properties_have_cycles_names_items_and_defaults(bpy_clrt):
    """Sampling > Viewport > Denoise (core/viewport.py): the same names, defaults and enum items as Cycles';
    the denoiser's AUTO is Cycles' default, and OIDN, the only one CLRT has, keeps Cycles' item number."""
    scene = bpy_clrt.context.scene
    ours, cycles = scene.clrt.bl_rna.properties, scene.cycles.bl_rna.properties
    for name in VIEWPORT_NAMES:
        assert getattr(scene.clrt, name) == getattr(scene.cycles, name), name
    assert [(i.identifier, i.value) for i in ours["preview_denoiser"].enum_items] == \
        [('AUTO', 0), ('OPENIMAGEDENOISE', 4)]
    for name in VIEWPORT_NAMES[2:5]:
        assert [(i.identifier, i.value) for i in ours[name].enum_items] == \
            [(i.identifier, i.value) for i in cycles[name].enum_items], name
    start = ours["preview_denoising_start_sample"]
    assert (start.hard_min, start.hard_max) == (cycles["preview_denoising_start_sample"].hard_min,
                                                cycles["preview_denoising_start_sample"].hard_max)
    # ... and they reach the viewport session's settings (off: no denoising)
    from addon import settings

    class Engine:
        def get_preview_pixel_size(self, scene):
            return 1

    assert settings.viewport_settings(Engine(), scene).denoising is None
    scene.clrt.use_preview_denoising = True
    scene.clrt.preview_denoising_input_passes, scene.clrt.preview_denoising_start_sample = 'RGB', 5
    try:
        vs = settings.viewport_settings(Engine(), scene)
        assert (vs.denoising.input_passes, vs.denoising.prefilter, vs.denoising.quality, vs.denoise_start_sample) \
            == ('RGB', 'FAST', 'BALANCED', 5)
    finally:
        scene.clrt.use_preview_denoising = False
        scene.clrt.preview_denoising_input_passes, scene.clrt.preview_denoising_start_sample = 'RGB_ALBEDO', 1


@pytest.fixture(scope="module")
def denoised(bpy_clrt, renders, tmp_path_factory):
    bpy = bpy_clrt
    tmp = tmp_path_factory.mktemp("clrt_denoise")
    scene = bpy.context.scene
    scene.render.use_compositing = False
    scene.view_layers[0].use_pass_normal = False  # the denoiser reads its guides whether they are written or not
    scene.view_layers[0].clrt.use_pass_albedo = False
    off = _render(bpy, scene, tmp / "off.exr", NOISY_SAMPLES, 1, compositing=False)
    scenes.configure(scene, 'CLRT', NOISY_SAMPLES, 1, BOUNCES)
    scene.clrt.use_denoising = True
    try:
        scene.render.filepath = str(tmp / "on.exr")
        bpy.ops.render.render(write_still=True)
    finally:
        scene.clrt.use_denoising = False
    return off, scenes.read_exr(str(tmp / "on.exr"), keep_layer=True)


def test_a_render_with_denoising_writes_the_denoised_combined_and_the_noisy_image(renders, denoised):
    off, on = denoised
    assert "ViewLayer.Noisy Image" not in off and "ViewLayer.Normal" not in off
    assert "ViewLayer.Normal" not in on and "ViewLayer.Denoising Albedo" not in on
    noisy, clean = on["ViewLayer.Noisy Image"], on["ViewLayer.Combined"]
    assert noisy.shape == clean.shape == (SIZE, SIZE, 4)
    np.testing.assert_array_equal(noisy, off["ViewLayer.Combined"])  # the same seed's render, as it came
    np.testing.assert_array_equal(noisy, renders["guided"]["ViewLayer.Combined"])
    reference = renders["reference"]["ViewLayer.Combined"]
    e_noisy, e_clean = _rmse(noisy, reference), _rmse(clean, reference)
    ratio = e_clean / e_noisy
    m_ref, m_noisy, m_clean = _mean(reference), _mean(noisy), _mean(clean)
    print(f"\nCLRT denoise: RMSE to {REFERENCE_SAMPLES} spp: noisy {e_noisy:.4f}, denoised {e_clean:.4f}, ratio "
          f"{ratio:.3f}; mean reference {m_ref:.4f}, noisy {m_noisy:.4f}, denoised {m_clean:.4f}")
    assert ratio < 0.45, f"denoised RMSE {e_clean:.4f} is {ratio:.2f}x the noisy {e_noisy:.4f} (want < 0.45)"
    assert abs(m_clean / m_ref - 1) < 0.03, f"denoised mean {m_clean:.4f} vs reference {m_ref:.4f}"
    assert abs(m_clean / m_noisy - 1) < 0.015, f"denoised mean {m_clean:.4f} vs its input {m_noisy:.4f}"
