"""Cryptomatte against Cycles and Blender's compositor (bpy 5.0.1, multilayer EXR): CLRT's CryptoObject00 / 01
(and Material, Asset) hold the same IDs as Cycles' exactly and each object's coverage within noise, the render
carries the manifest metadata, and the compositor's Cryptomatte node, picking an object by name, isolates it."""

import numpy as np
import pytest

from . import scenes

pytestmark = pytest.mark.blender
SIZE, SAMPLES = 32, 64


def crypto_scene():
    """A floor, a cube on it and a small sphere parented to the cube (its asset is the cube), a sun; Cryptomatte
    Object, Material and Asset on, Levels 4 (two passes each)."""
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    v, f = scenes.quad(8.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor Mat", (0.7, 0.6, 0.5)))
    bpy.ops.mesh.primitive_cube_add(size=1.2, location=(-0.3, 0, 0.6))
    cube = bpy.context.object
    cube.name = "Cube"
    cube.data.materials.append(scenes.material("Cube Mat", (0.2, 0.4, 0.8)))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.35, location=(0.9, -0.2, 0.35))
    ball = bpy.context.object
    ball.name = "Ball"
    ball.data.materials.append(scenes.material("Ball Mat", (0.8, 0.3, 0.2)))
    ball.parent = cube
    ball.matrix_parent_inverse = cube.matrix_world.inverted()
    scenes.add_light('SUN', (0, 0, 5), energy=2.0)
    scenes.add_camera((0, -4.0, 2.6), (0.2, 0, 0.4), lens=40.0)
    layer = scene.view_layers[0]
    layer.use_pass_cryptomatte_object = layer.use_pass_cryptomatte_material = True
    layer.use_pass_cryptomatte_asset = True
    layer.pass_cryptomatte_depth = 4
    return scene


def coverage(passes, prefix, ident):
    table = np.concatenate([passes[f"{prefix}00"], passes[f"{prefix}01"]], axis=-1).reshape(SIZE, SIZE, 4, 2)
    return np.where(table[..., 0] == ident, table[..., 1], 0.0).sum(axis=-1)


def exr_metadata(path):
    import OpenImageIO as oiio
    inp = oiio.ImageInput.open(path)
    try:
        return {a.name: a.value for a in inp.spec().extra_attribs if "cryptomatte" in a.name}
    finally:
        inp.close()


@pytest.fixture(scope="module")
def renders(bpy_clrt, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("crypto")
    scene = crypto_scene()
    out = {}
    for engine in ("CLRT", "CYCLES"):
        path = str(tmp / f"{engine}.exr")
        out[engine] = (scenes.render(scene, engine, SAMPLES, 1, path=path), exr_metadata(path))
    return scene, out, tmp


def test_ids_match_cycles_exactly_and_coverage_within_noise(renders):
    """Both engines, 64 samples: every ID in CLRT's passes is one of Cycles' and every object Cycles sees CLRT
    sees; per object (and material, asset) the coverage of each pixel within 0.15 and its mean over the frame
    within 0.003. Measured: worst pixel 0.0625 (4 of 64 samples; an edge pixel's binomial sigma at 64 samples is
    up to 0.0625 per engine), means within 0.0002 (Floor 0.5572 / 0.5574, Cube 0.1366 / 0.1365, Ball 0.0243 /
    0.0242, asset Cube 0.1609 / 0.1607)."""
    from addon.core import cryptomatte as C
    _, out, _ = renders
    clrt, cycles = out["CLRT"][0], out["CYCLES"][0]
    names = {"CryptoObject": ["Floor", "Cube", "Ball"], "CryptoMaterial": ["Floor Mat", "Cube Mat", "Ball Mat"],
             "CryptoAsset": ["Floor", "Cube"]}
    for prefix, objects in names.items():
        for k in ("00", "01"):
            assert clrt[prefix + k].shape == cycles[prefix + k].shape == (SIZE, SIZE, 4), prefix + k
        ids = lambda p: {float(v) for k in ("00", "01") for v in p[prefix + k][..., 0::2].ravel() if v != 0}
        assert ids(clrt) == ids(cycles) == {float(C.name_id(n)) for n in objects}, prefix
        total = np.zeros((SIZE, SIZE))
        for name in objects:
            a, b = coverage(clrt, prefix, C.name_id(name)), coverage(cycles, prefix, C.name_id(name))
            total += a
            worst, mean = np.abs(a - b).max(), abs(a.mean() - b.mean())
            print(f"{prefix} {name}: worst pixel {worst:.4f}, means {a.mean():.4f} / {b.mean():.4f}")
            assert worst < 0.15 and mean < 0.003, (prefix, name, worst, mean)
        assert total.max() <= 1.0 + 1e-5  # the sky, past the floor, has no ID (as in Cycles)


def test_the_render_carries_cycles_manifest_metadata(renders):
    """The file's cryptomatte/<layer hash>/name, hash, conversion and manifest keys, as Cycles writes them; each
    manifest entry of CLRT's is Cycles' (whose manifests also list the lights, the world and its default
    shaders, which no camera ray of CLRT's hits)."""
    import json
    _, out, _ = renders
    clrt, cycles = out["CLRT"][1], out["CYCLES"][1]
    assert len(cycles) == 12 and set(clrt) == set(cycles), sorted(set(cycles) ^ set(clrt))
    for key in cycles:
        if key.endswith("manifest"):
            ours, theirs = json.loads(clrt[key]), json.loads(cycles[key])
            assert ours and ours.items() <= theirs.items(), (key, ours, theirs)
        else:
            assert clrt[key] == cycles[key], (key, clrt[key], cycles[key])


def test_the_compositor_cryptomatte_node_isolates_the_cube(bpy_clrt, renders):
    """Render Layers' Cryptomatte layer through the Cryptomatte node with matte "Cube" -> Group Output: > 0.99
    where CLRT's coverage of the cube is 1, < 0.01 where it is 0, the coverage itself at the edges (0.02)."""
    from addon.core import cryptomatte as C
    bpy = bpy_clrt
    scene, out, tmp = renders
    tree = bpy.data.node_groups.new("Crypto", "CompositorNodeTree")
    scene.compositing_node_group = tree
    tree.interface.new_socket("Image", in_out='OUTPUT', socket_type='NodeSocketColor')
    node = tree.nodes.new("CompositorNodeCryptomatteV2")
    node.source = 'RENDER'
    node.scene = scene
    node.layer_name = "ViewLayer.CryptoObject"
    node.matte_id = "Cube"
    output = tree.nodes.new("NodeGroupOutput")
    tree.links.new(node.outputs["Matte"], output.inputs["Image"])
    scene.render.use_compositing = True
    try:
        scenes.configure(scene, 'CLRT', SAMPLES, 1)
        path = str(tmp / "composite.exr")
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        layers = scenes.read_exr(path, keep_layer=True)
    finally:
        scene.render.use_compositing = False
    composite = [v for k, v in layers.items() if k.startswith("Composite")]
    assert composite, sorted(layers)
    matte = composite[0][..., 0]
    cube = coverage(out["CLRT"][0], "CryptoObject", C.name_id("Cube"))
    print("matte inside", matte[cube == 1].min(), "outside", matte[cube == 0].max())
    assert (cube == 1).sum() > 20 and (cube == 0).sum() > 20
    assert matte[cube == 1].min() > 0.99 and matte[cube == 0].max() < 0.01
    np.testing.assert_allclose(matte, cube, atol=0.02)
