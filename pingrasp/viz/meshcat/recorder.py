"""A meshcat window without a server: the scene tree recorded in memory.

:class:`SceneRecorder` accepts the commands a ``meshcat.Visualizer`` sends and keeps the
scene tree as meshcat's server does, so the scene can be written as meshcat's
self-contained static HTML page and inspected by the tests; :class:`_TeeWindow` sends
every command to a recorder and (optionally) to a live viewer.
"""

from __future__ import annotations

import webbrowser
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...exceptions import InputError

Array = NDArray[np.float64]


_STATIC_HTML = """
                <!DOCTYPE html>
                <html>
                    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
                    <body>
                        <div id="meshcat-pane">
                        </div>
                        <script>
                            {mainminjs}
                        </script>
                        <script>
                            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
                            {commands}
                        </script>
                         <style>
                            body {{margin: 0; }}
                            #meshcat-pane {{
                                width: 100vw;
                                height: 100vh;
                                overflow: hidden;
                            }}
                        </style>
                        <script id="embedded-json"></script>
                    </body>
                </html>
            """  # noqa: E501 - verbatim copy of meshcat 0.3.2's get_scene page


class SceneRecorder:
    """A meshcat window without a server: it records the scene tree in memory.

    It accepts the commands a ``meshcat.Visualizer`` sends (``Visualizer(window=rec)``)
    and keeps the latest object, transform, properties and animation of every path, as
    meshcat's server does, so that :meth:`get_scene` returns the same self-contained HTML
    page as ``Visualizer.static_html()``.
    """

    web_url: str | None = None

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree: Any = SceneTree()

    def send(self, command: Any) -> None:
        """Record one meshcat command (an object with ``lower()``)."""
        import umsgpack

        data = command.lower()
        self._record(str(data["type"]), str(data["path"]), umsgpack.packb(data))

    def _record(self, cmd: str, path_text: str, packed: bytes) -> None:
        from meshcat.servers.tree import SceneTree, find_node

        path = [p for p in path_text.split("/") if p]
        if cmd == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if cmd == "set_object":
            node.object = packed
            node.properties = []
        elif cmd == "set_transform":
            node.transform = packed
        elif cmd == "set_property":
            node.properties.append(packed)
        elif cmd == "set_animation":
            node.animation = packed

    def get_scene(self) -> str:
        """The scene as meshcat's self-contained static HTML page."""
        from meshcat.servers.tree import walk
        from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

        parts = []
        for node in walk(self.tree):
            if node.object is not None:
                parts.append(create_command(node.object))
            for p in node.properties:
                parts.append(create_command(p))
            if node.transform is not None:
                parts.append(create_command(node.transform))
            if node.animation is not None:
                parts.append(create_command(node.animation))
        js = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
        return _STATIC_HTML.format(mainminjs=js, commands="".join(parts))

    # ------------------------------------------------------------- inspection
    def _node(self, path: str) -> Any:
        node = self.tree
        for part in [p for p in path.split("/") if p]:
            if part not in node:
                raise InputError("path", f"no scene node '{path}'")
            node = node[part]
        return node

    def paths(self) -> list[str]:
        """Paths of the nodes that hold an object (geometry), in drawing order."""
        out: list[str] = []

        def visit(node: Any, prefix: str) -> None:
            for name, child in node.items():
                path = f"{prefix}/{name}"
                if child.object is not None:
                    out.append(path)
                visit(child, path)

        visit(self.tree, "")
        return out

    def nodes(self) -> list[str]:
        """Paths of every node of the tree (groups included)."""
        out: list[str] = []

        def visit(node: Any, prefix: str) -> None:
            for name, child in node.items():
                path = f"{prefix}/{name}"
                out.append(path)
                visit(child, path)

        visit(self.tree, "")
        return out

    def object(self, path: str) -> dict[str, Any] | None:
        """The ``set_object`` command at ``path`` (decoded), or None."""
        import umsgpack

        node = self._node(path)
        return None if node.object is None else dict(umsgpack.unpackb(node.object))

    def transform(self, path: str) -> Array:
        """The node's own transform (identity if none), shape (4, 4)."""
        import umsgpack

        node = self._node(path)
        if node.transform is None:
            return np.eye(4)
        matrix = umsgpack.unpackb(node.transform)["matrix"]
        return np.asarray(matrix, dtype=float).reshape(4, 4).T

    def world_transform(self, path: str) -> Array:
        """Product of the transforms from the root to ``path``, shape (4, 4)."""
        parts = [p for p in path.split("/") if p]
        out = np.eye(4)
        for i in range(1, len(parts) + 1):
            out = out @ self.transform("/" + "/".join(parts[:i]))
        return out

    def properties(self, path: str) -> dict[str, Any]:
        """The properties set on ``path`` (latest value of each)."""
        import umsgpack

        out: dict[str, Any] = {}
        for p in self._node(path).properties:
            d = umsgpack.unpackb(p)
            out[str(d["property"])] = d["value"]
        return out

    def animation(self) -> dict[str, Any] | None:
        """The scene's ``set_animation`` command (decoded), or None."""
        import umsgpack

        node = self.tree
        return None if node.animation is None else dict(umsgpack.unpackb(node.animation))


class _TeeWindow:
    """Sends every command to a recorder and (optionally) to a live meshcat window."""

    def __init__(self, recorder: SceneRecorder, live: Any | None) -> None:
        self.recorder = recorder
        self.live = live

    @property
    def web_url(self) -> str | None:
        return None if self.live is None else getattr(self.live, "web_url", None)

    def send(self, command: Any) -> None:
        self.recorder.send(command)
        if self.live is not None:
            self.live.send(command)

    def get_scene(self) -> str:
        return self.recorder.get_scene()

    def open(self) -> _TeeWindow:
        if self.web_url:
            webbrowser.open(self.web_url, new=2)
        return self

    def get_image(self) -> Any:
        if self.live is None:
            raise InputError("viewer", "images need a live viewer (a browser connected)")
        return self.live.get_image()
