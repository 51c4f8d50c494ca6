"""Shader programs in whole renders: a program is data (changing it rebuilds no kernel), its results reach the
shading (emission, closure inputs, closure weights), and a scene without programs keeps its images."""

import numpy as np

from addon.core import SceneArrays
from addon.core import svm
from addon.core.camera import Camera, look_at
from addon.core.device import Device
from addon.core.integrator import Renderer, RenderSettings, SceneOnDevice
from addon.core.materials import Closure
from addon.core.procedural import quad
from addon.core.svm import ProgramBuilder


def emitting_plane(program=None, emission=(0.0, 0.0, 0.0)):
    """A unit square (UV = its xy) filling an orthographic camera's view exactly, black, emitting `emission` or
    what its material's program says."""
    tris = quad((0, 0, 0), (1, 0, 0), (0, 1, 0))
    uvs = tris[:, :, :2].copy()
    cam = Camera(kind="ORTHO", ortho_scale=1.0, matrix_world=look_at((0.5, 0.5, 2.0), (0.5, 0.5, 0.0), (0, 1, 0)),
                 sensor_fit="HORIZONTAL")
    return SceneArrays(triangles=tris, uvs=uvs, material_albedo=[[0, 0, 0]], material_emission=[emission],
                       camera=cam, closures=[[Closure(base_color=(0, 0, 0))]],
                       programs=None if program is None else [program])


def uv_emission_program(scale=1.0, op="MULTIPLY"):
    """emission = (u, v, 0) op scale."""
    b = ProgramBuilder()
    uv = b.geometry("uv")
    b.bind_emission(b.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS[op], (uv, b.const(scale), None)))
    return b.finish()


def test_program_emission_is_the_uv_at_each_pixel(device):
    """The emission program (u, v, 0) on a square that fills the view: each pixel is its centre's UV (the pixel
    filter is symmetric and the emission linear, so filtering leaves the centre's value in expectation). The
    filter's random offsets are the only noise: measured max error 0.0052 over the inner pixels at 8 samples,
    so 0.0013 at 128; the bound is 0.002 (a UV off by one pixel is 0.06)."""
    w = h = 16
    image = Renderer(emitting_plane(uv_emission_program()), device).render(
        RenderSettings(width=w, height=h, samples=128, max_bounces=0)).read_combined()
    x = (np.arange(w) + 0.5) / w
    y = 1.0 - (np.arange(h) + 0.5) / h  # row 0 at the top
    inner = (slice(2, -2), slice(2, -2))  # the filter reaches past the square's edges at the border
    np.testing.assert_allclose(image[..., 0][inner], np.broadcast_to(x, (h, w))[inner], atol=2e-3)
    np.testing.assert_allclose(image[..., 1][inner], np.broadcast_to(y[:, None], (h, w))[inner], atol=2e-3)
    assert np.abs(image[..., 2]).max() < 1e-6


def test_editing_a_program_rebuilds_no_kernel(tmp_path, monkeypatch, device):
    """Renders of programs that differ in a value and in an operation (a link edit) build one OpenCL program:
    the program buffer changes, the compiled kernels do not. The images follow the programs."""
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path))
    fresh = Device(device.info)
    settings = RenderSettings(width=8, height=8, samples=2, max_bounces=0)
    images, kernel_programs = [], []
    for program in (uv_emission_program(1.0), uv_emission_program(2.0), uv_emission_program(0.5, "ADD")):
        renderer = Renderer(emitting_plane(program), fresh)
        images.append(renderer.render(settings).read_combined())
        kernel_programs.append(renderer.on_device.kernel_program)
    assert fresh.compile_count == 1
    assert all(p is kernel_programs[0] for p in kernel_programs)
    np.testing.assert_allclose(images[1][..., :2], 2 * images[0][..., :2], rtol=1e-5)
    inner = (slice(2, -2), slice(2, -2), slice(0, 2))  # border pixels' filters also see the black background
    np.testing.assert_allclose(images[2][inner], images[0][inner] + 0.5, rtol=1e-5)
    # update_shading (the viewport's material edit) swaps the program buffer alone
    on_device = renderer.on_device
    on_device.update_shading(emitting_plane(uv_emission_program(3.0)))
    again = Renderer(on_device, fresh).render(settings).read_combined()
    assert fresh.compile_count == 1
    np.testing.assert_allclose(again[..., :2], 3 * images[0][..., :2], rtol=1e-5)


def test_the_interpreter_is_built_only_for_scenes_with_programs(tmp_path, monkeypatch, device):
    """A scene without shader programs gets the build without the interpreter (CLRT_FEATURE_SVM 0: a smaller
    shade kernel, 1.3x the samples/s on an H100), one with programs the build with it; update_shading (the viewport's
    material edit) switches between them when a program appears or goes, and each image is the fresh render's.
    Without the switch the program's emission would be ignored (the build without the interpreter renders the
    material's own emission, black here)."""
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path))
    fresh = Device(device.info)
    settings = RenderSettings(width=8, height=8, samples=2, max_bounces=0)
    plain = emitting_plane(emission=(0.25, 0.5, 0.75))
    programmed = emitting_plane(uv_emission_program(1.0))
    on_device = SceneOnDevice(fresh, plain)
    first = on_device.kernel_program
    plain_image = Renderer(on_device, fresh).render(settings).read_combined()
    np.testing.assert_allclose(plain_image[2:-2, 2:-2, :3], np.broadcast_to((0.25, 0.5, 0.75), (4, 4, 3)),
                               rtol=1e-5)
    on_device.update_shading(programmed)
    assert on_device.kernel_program is not first and fresh.compile_count == 2
    switched = Renderer(on_device, fresh).render(settings).read_combined()
    reference = Renderer(SceneOnDevice(fresh, programmed), fresh).render(settings).read_combined()
    assert switched[..., 0].max() > 0.5  # the UV ramp, not black
    np.testing.assert_array_equal(switched, reference)
    on_device.update_shading(plain)  # and back: the first build again, from memory
    assert on_device.kernel_program is first and fresh.compile_count == 2
    np.testing.assert_array_equal(Renderer(on_device, fresh).render(settings).read_combined(), plain_image)


def lit_plane(closures, programs=None):
    """A plane under a sun, a perspective camera above it: one material with the given closures."""
    from addon.core import lights as L
    tris = quad((-1, -1, 0), (2, 0, 0), (0, 2, 0))
    cam = Camera(matrix_world=look_at((0.3, -0.4, 2.5), (0, 0, 0)), lens=30.0)
    return SceneArrays(triangles=tris, uvs=np.zeros((2, 3, 2), np.float32), material_albedo=[[0.5, 0.5, 0.5]],
                       material_emission=[[0, 0, 0]], camera=cam, closures=[closures], programs=programs,
                       lights=L.light_table([L.sun_light((0.3, 0.2, -1.0), 2.0)]))


def test_a_program_computing_the_constants_renders_the_constant_material(device):
    """Closure inputs from a program that computes the material's own constants (base colour, roughness,
    metallic, the weights of a two-closure mix) render the same image as the constant material, sample for
    sample (the same random numbers pick the same closures): exactly equal up to float rounding."""
    base = [Closure(base_color=(0.7, 0.3, 0.2), roughness=0.4, specular_ior_level=0.5, weight=0.6),
            Closure(base_color=(0.2, 0.5, 0.8), metallic=1.0, roughness=0.25, weight=0.4)]
    b = ProgramBuilder()
    half = b.const(0.5)
    b.bind(0, "base_color", b.emit(svm.SVM_MIX, svm.SVM_MIX_COLOR, (half, b.const((0.6, 0.2, 0.1)),
                                                                     b.const((0.8, 0.4, 0.3)))))
    b.bind(0, "roughness", b.math("MULTIPLY", b.const(0.8), half))
    b.bind(1, "metallic", b.math("ADD", half, half))
    b.bind(1, "roughness", b.math("SQRT", b.const(0.0625)))
    # weights as a factor on each closure: the constant weights 0.6, 0.4 times 1 from the program
    b.bind(0, "weight", b.math("SUBTRACT", b.const(1.5), half))
    b.bind(1, "weight", b.math("ADD", half, half))
    program = b.finish()
    settings = RenderSettings(width=24, height=16, samples=4, max_bounces=2, seed=3)
    constant = Renderer(lit_plane(base), device).render(settings).read_combined()
    procedural = Renderer(lit_plane(base, [program]), device).render(settings).read_combined()
    assert constant[..., :3].mean() > 0.05
    np.testing.assert_allclose(procedural, constant, rtol=1e-5, atol=1e-6)


def test_programs_round_trip_through_npz(tmp_path):
    scene = emitting_plane(uv_emission_program(2.0))
    scene.save(tmp_path / "p.npz")
    back = SceneArrays.load(tmp_path / "p.npz")
    assert np.array_equal(back.programs[0].records.view(np.int32), scene.programs[0].records.view(np.int32))
    assert back.programs[0].emission == scene.programs[0].emission
    assert SceneArrays.load(tmp_path / "p.npz").normalized().programs[0].bindings == {}


def test_bad_programs_are_refused_with_a_clear_error():
    import pytest
    from addon.core import SceneError
    bad = svm.Program(np.full((2, 4), svm.SVM_MATH, np.int32).view(np.float32))  # Math, Math, no SVM_END
    with pytest.raises(SceneError, match="material 0"):
        emitting_plane(bad).normalized()
    b = ProgramBuilder()
    b.bind(3, "roughness", b.const(0.2))
    with pytest.raises(SceneError, match="closure it does not have"):
        emitting_plane(b.finish()).normalized()


def test_world_program_lights_the_scene_and_knows_camera_rays(device):
    """A world whose program is (0.6, 0.6, 0.6) for every ray but camera rays, which see black (Light Path's Is
    Camera Ray, the usual 'light the scene, hide the sky' trick). A white Lambertian square seen from above under
    it reflects albedo x L = 0.5 x 0.6 (the upper hemisphere is unoccluded: a furnace), found both by light
    sampling and by bounces; the sky around it is exactly black. Tolerance: 4 sigma of the square's mean, sigma
    from the pixel spread."""
    b = ProgramBuilder()
    camera_ray = b.geometry("is_camera_ray")
    sky = b.emit(svm.SVM_MIX, svm.SVM_MIX_VECTOR, (camera_ray, b.const((0.6, 0.6, 0.6)), b.const((0.0, 0.0, 0.0))))
    b.bind_emission(sky)
    world = b.finish()
    tris = quad((-1, -1, 0), (2, 0, 0), (0, 2, 0))
    cam = Camera(kind="ORTHO", ortho_scale=3.0, matrix_world=look_at((0, 0, 3), (0, 0, 0), (0, 1, 0)),
                 sensor_fit="HORIZONTAL")
    scene = SceneArrays(triangles=tris, material_albedo=[[0.5, 0.5, 0.5]], material_emission=[[0, 0, 0]],
                        camera=cam, closures=[[Closure(base_color=(0.5, 0.5, 0.5))]], world_color=(0.6, 0.6, 0.6),
                        world_program=world)
    image = Renderer(scene, device).render(RenderSettings(width=30, height=30, samples=64, max_bounces=1)
                                           ).read_combined()
    square = image[7:23, 7:23, :3]
    sigma = square.std() / np.sqrt(square.size)
    assert abs(square.mean() - 0.3) < 4 * sigma + 1e-3, (square.mean(), sigma)
    assert np.all(image[:3, :, :3] == 0.0) and np.all(image[-3:, :, :3] == 0.0)


def test_light_path_ray_kinds(device):
    """A vertical emitter standing on a smooth metal mirror, seen directly and in the mirror: with a program that
    emits only to glossy rays (Light Path's Is Glossy Ray) the camera sees only its reflection; with one that
    emits only to camera rays (Is Camera Ray) only the emitter itself. The two bright regions are disjoint, the
    reflection below the emitter, and the reflection is the emission times the mirror's reflectance (F0 0.9,
    Schlick: between 0.9 and 1)."""
    b = ProgramBuilder()
    b.bind_emission(b.convert("splat", b.geometry("is_glossy_ray")))
    glossy_only = b.finish()
    b = ProgramBuilder()
    b.bind_emission(b.convert("splat", b.geometry("is_camera_ray")))
    camera_only = b.finish()
    mirror = quad((-3, -3, 0), (6, 0, 0), (0, 6, 0))
    emitter = quad((-0.5, 1.0, 0.2), (1, 0, 0), (0, 0, 1))
    cam = Camera(matrix_world=look_at((0, -3, 1.0), (0, 1, 0.3)), lens=35.0)
    images = []
    for program in (glossy_only, camera_only):
        scene = SceneArrays(triangles=np.concatenate([mirror, emitter]), material_ids=[0, 0, 1, 1],
                            material_albedo=[[0.9] * 3, [0] * 3], material_emission=[[0] * 3] * 2, camera=cam,
                            closures=[[Closure(base_color=(0.9, 0.9, 0.9), metallic=1.0, roughness=0.0)],
                                      [Closure(weight=0.0)]], programs=[None, program])
        images.append(Renderer(scene, device).render(RenderSettings(width=48, height=36, samples=4, max_bounces=2)
                                                     ).read_combined()[..., 0])
    reflected, direct = (img > 0.5 for img in images)
    assert reflected.sum() > 20 and direct.sum() > 20
    assert not (reflected & direct).any()
    rows = np.arange(36)[:, None]
    assert rows[reflected.any(axis=1)].min() > rows[direct.any(axis=1)].mean()  # the reflection is lower
    inner = images[0][reflected]
    assert 0.88 < np.median(inner) <= 1.0 + 1e-6, np.median(inner)
    assert np.median(images[1][direct]) == 1.0


def test_the_outlined_interpreter_renders_the_same_image(tmp_path, monkeypatch, device):
    """$CLRT_SVM_OUTLINED=1 builds the kernels with the interpreter and the texture functions out of line (a GPU
    build-time candidate, kernels/svm_run.cl). Inlining or not changes no arithmetic, so a program using the
    interpreter's texture path (a colour Noise texture of the UV) renders the bit-identical image either way;
    each build is fresh (own cache folder), so both variants are compiled and compared."""
    from addon.core import svm_textures
    b = ProgramBuilder()
    noise = svm_textures.noise(b, b.geometry("uv"), b.const(0.0), b.const(6.0), b.const(3.0), b.const(0.5),
                               b.const(2.0), b.const(0.0), b.const(1.0), b.const(0.3), dims=3, kind=0,
                               normalize=True, color=True)
    b.bind_emission(noise)
    scene = emitting_plane(b.finish())
    settings = RenderSettings(width=16, height=16, samples=4, max_bounces=1)
    images = []
    for outlined in ("0", "1"):
        monkeypatch.setenv("CLRT_SVM_OUTLINED", outlined)
        monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path / outlined))
        fresh = Device(device.info)
        renderer = Renderer(scene, fresh)
        images.append(renderer.render(settings).read_combined())
        assert fresh.compile_count == 1
        options = renderer.on_device.kernel_program.get_build_info(fresh.device, fresh.cl.program_build_info.OPTIONS)
        assert ("-DCLRT_SVM_OUTLINED=1" in options) == (outlined == "1"), options
    assert images[0][..., :3].std() > 0.01  # the texture varies over the square: the interpreter really ran
    np.testing.assert_array_equal(images[0], images[1])
