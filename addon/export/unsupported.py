"""Unsupported: what the node-graph compilers (export/shader_graph.py, texture_nodes.py, light_nodes.py) raise for a
node they cannot evaluate. Its own module, so the compilers share it without importing one another."""


class Unsupported(Exception):
    """A node (or one of its settings) the compiler cannot evaluate; the message names it."""

    def __init__(self, node, detail=None):
        self.node = node
        label = node.bl_label or node.bl_idname
        super().__init__(f"the {label} node {node.name!r}" + (f" ({detail})" if detail else ""))
