"""The world -> the core's background: a constant radiance (Background node colour x strength), or an environment
texture times strength.

As in Cycles, a Background whose Color is linked to an Environment Texture emits the texture's colour times
Strength (the unlinked Color value plays no part). The texture's Vector input may come straight from a Texture
Coordinate node's Generated output (the view direction, what an unlinked input means too) or through a Mapping
node whose only effect is a rotation; its rotation becomes the core's world_rotation.

Any other graph feeding the Background's Color or Strength (Light Path, Mix, Math, Texture Coordinate, ...)
compiles into the world's shader program (export/shader_graph.py), which the kernels run for every ray that
escapes and every light sample of the world. Light sampling then weighs the world by the unlinked Color x
Strength (an estimate: the samples stay unbiased, only their share changes)."""

from dataclasses import dataclass, field

import numpy as np

from .node_tree import active_output, input_value, linked_node, uses_nodes
from .volumes import volume_record


@dataclass
class Background:
    color: np.ndarray = field(default_factory=lambda: np.zeros(3, np.float32))  # radiance, or the texture's factor
    texture: int = -1  # index into the export's textures of an equirectangular environment; -1: none
    rotation: np.ndarray = None  # (3, 3) world -> environment frame; None: identity
    program: object = None  # core.svm.Program whose emission register is the radiance; None: color/texture


MIST_FALLOFF = {"QUADRATIC": 2.0, "LINEAR": 1.0, "INVERSE_QUADRATIC": 0.5}  # the exponent of each falloff


def export_mist(world):
    """World > Mist Pass as SceneArrays.mist (start, depth, falloff exponent); None without a world (defaults)."""
    if world is None:
        return None
    ms = world.mist_settings
    return np.array([ms.start, ms.depth, MIST_FALLOFF.get(ms.falloff, 2.0)], np.float32)


def export_ao_distance(world):
    """World > Ambient Occlusion > Distance as SceneArrays.ao_distance (the AO pass's reach, as Cycles reads it);
    None without a world (the default)."""
    if world is None or getattr(world, "light_settings", None) is None:
        return None
    return float(world.light_settings.distance)


def export_world_volume(world, warn):
    """The World Output's Volume as a homogeneous medium filling all space (export.volumes record), or None."""
    if world is None or not uses_nodes(world):
        return None
    out = active_output(world.node_tree, "ShaderNodeOutputWorld")
    if out is None or out.inputs.get("Volume") is None:
        return None
    problems = []
    record = volume_record(out.inputs["Volume"], problems)
    if problems:
        warn(f"World {world.name!r} Volume: " + "; ".join(problems))
    return record


def export_world(world, texture_table, warn, view_layer_rgba=None):
    """The scene's Background (texture_table: export.textures.TextureTable for environment images;
    view_layer_rgba: what a View Layer Attribute node reads, export/attributes.py)."""
    if world is None:
        return Background()
    if not uses_nodes(world):
        return Background(color=np.asarray(world.color[:3], np.float32))
    out = active_output(world.node_tree, "ShaderNodeOutputWorld")
    found = linked_node(out.inputs["Surface"]) if out is not None else None
    if found is None:
        return Background()
    node = found[0]
    if node.bl_idname != "ShaderNodeBackground":
        warn(f"World {world.name!r}: the {node.bl_label} node is not supported yet (black background)")
        return Background()
    color_socket = node.inputs["Color"]
    source = linked_node(color_socket)
    environment = source is not None and source[0].bl_idname == "ShaderNodeTexEnvironment"
    if (source is not None and not environment) or linked_node(node.inputs["Strength"]) is not None:
        programmed = program_background(world, node, texture_table, warn, view_layer_rgba)
        if programmed is not None:
            return programmed
    problems = []
    strength = input_value(node, ("Strength",), problems, 1.0)
    background = None
    if source is not None:
        tex_node, out_socket = source
        if tex_node.bl_idname == "ShaderNodeTexEnvironment" and out_socket.name == "Color":
            background = environment_background(world, tex_node, strength, texture_table, warn)
            if background is None:
                problems.append(f"{tex_node.name} cannot be used")
        else:
            problems.append(f"{node.name}.Color is linked to {tex_node.bl_label} ({out_socket.name})")
    if problems:
        warn(f"World {world.name!r}: " + "; ".join(problems) + " (not supported; using the unlinked value)")
    if background is not None:
        return background
    color = np.asarray(color_socket.default_value[:3], np.float64) * strength
    return Background(color=np.asarray(color, np.float32))


def program_background(world, node, texture_table, warn, view_layer_rgba=None):
    """The Background of a world whose Color or Strength a node graph computes: its shader program (radiance =
    Color x Strength), or None (warned) when the graph cannot be compiled. Its attribute channels are its own:
    the background reads every mesh and object attribute as missing, as Cycles does; View Layer ones are
    constants."""
    from ..core import svm
    from .attributes import AttributeChannels
    from .shader_graph import GraphCompiler
    problems = []
    graph = GraphCompiler(texture_table, note=lambda message, node=None: problems.append(message),
                          attributes=AttributeChannels(view_layer_rgba))
    color = graph.input(node.inputs["Color"], "color")
    strength = graph.input(node.inputs["Strength"], "float")
    if color is None or strength is None:
        warn(f"World {world.name!r}: " + "; ".join(problems))
        return None
    b = graph.b
    b.bind_emission(b.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS["SCALE"], (color, None, strength)))
    try:
        program = b.finish()
    except svm.ProgramError as e:
        warn(f"World {world.name!r}: the node graph is too large for a shader program ({e})")
        return None
    estimate = np.asarray(node.inputs["Color"].default_value[:3], np.float64) * \
        float(node.inputs["Strength"].default_value)
    return Background(color=np.asarray(np.maximum(estimate, 0.0), np.float32), program=program)


def environment_background(world, node, strength, texture_table, warn):
    """Background of an Environment Texture node times strength, or None (with a warning) when it has no usable
    image."""
    if node.image is None:
        warn(f"World {world.name!r}: {node.name} has no image")
        return None
    if node.projection != "EQUIRECTANGULAR":
        warn(f"World {world.name!r}: {node.name}'s {node.projection} projection is not supported (read as "
             f"equirectangular)")
    if node.interpolation == "Cubic":
        warn(f"World {world.name!r}: {node.name}'s Cubic interpolation is not supported (Linear instead)")
    interpolation = "Closest" if node.interpolation == "Closest" else "Linear"
    # Linear rgb even for an 8-bit sRGB image: environment.cl and the importance table read texels directly.
    index = texture_table.add(node.image, interpolation, "REPEAT", linear=True)
    if index is None:
        return None
    rotation = vector_rotation(world, node, warn)
    return Background(color=np.full(3, strength, np.float32), texture=index,
                      rotation=None if rotation is None else rotation.astype(np.float32))


def vector_rotation(world, node, warn):
    """The (3, 3) rotation from world directions to the environment's frame that the Environment Texture's
    Vector input applies, or None for the identity."""
    found = linked_node(node.inputs["Vector"])
    if found is None:
        return None
    source, socket = found
    if source.bl_idname == "ShaderNodeTexCoord":
        if socket.name != "Generated":
            warn(f"World {world.name!r}: {node.name}.Vector uses the {socket.name} coordinates (not supported; "
                 f"the view direction instead)")
        return None
    if source.bl_idname != "ShaderNodeMapping":
        warn(f"World {world.name!r}: {node.name}.Vector is linked to {source.bl_label} (not supported; the view "
             f"direction instead)")
        return None
    feeder = linked_node(source.inputs["Vector"])
    if feeder is not None and not (feeder[0].bl_idname == "ShaderNodeTexCoord" and feeder[1].name == "Generated"):
        warn(f"World {world.name!r}: {source.name}.Vector is linked to {feeder[0].bl_label} ({feeder[1].name}) "
             f"(not supported; the view direction instead)")
    problems = []
    kind = source.vector_type
    rotation = np.asarray(input_value(source, ("Rotation",), problems, (0.0, 0.0, 0.0)), np.float64)
    scale = np.asarray(input_value(source, ("Scale",), problems, (1.0, 1.0, 1.0)), np.float64) \
        if "Scale" in source.inputs else np.ones(3)
    location = np.asarray(input_value(source, ("Location",), problems, (0.0, 0.0, 0.0)), np.float64) \
        if "Location" in source.inputs else np.zeros(3)
    if kind == "NORMAL":
        problems.append("the Normal type")
    if not np.allclose(scale, scale[0]) or scale[0] <= 0:
        problems.append(f"scale {tuple(np.round(scale, 4))} (only a uniform positive scale keeps directions)")
    if kind in ("POINT", "TEXTURE") and np.any(location != 0):
        problems.append("a location (directions have none)")
    if problems:
        warn(f"World {world.name!r}: {source.name} has " + "; ".join(problems) + " (not supported; only its "
             "rotation is used)")
    matrix = euler_xyz(rotation)
    # Point and Vector rotate the direction by R; Texture applies the inverse transform.
    return matrix.T if kind == "TEXTURE" else matrix


def euler_xyz(angles):
    """Blender's XYZ Euler rotation matrix: about X first, then Y, then Z (R = Rz Ry Rx)."""
    x, y, z = angles
    cx, sx, cy, sy, cz, sz = np.cos(x), np.sin(x), np.cos(y), np.sin(y), np.cos(z), np.sin(z)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx
