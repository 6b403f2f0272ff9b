"""The self-contained static page of a scene: HTML template, embedded commands, decoding.

The page carries the meshcat viewer script, the scene's commands as base64 msgpack in
``<script id="mm-fac-commands" type="application/json">`` and a legend; it opens from a file,
with no network.
"""

from __future__ import annotations

import base64
import json
import pathlib
import re
from collections.abc import Sequence
from typing import Any

import meshcat
import umsgpack

from mm_fac.errors import InputError
from mm_fac.viz.meshcat.commands import SceneCommand

_VIEWER_JS = pathlib.Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
_COMMANDS_ID = "mm-fac-commands"
_TREE_ID = "mm-fac-scene-tree"


def page_html(commands: Sequence[SceneCommand], legend: str) -> str:
    """The static page running ``commands`` in order on load, with the ``legend`` HTML.

    See :meth:`mm_fac.viz.meshcat.view.TrajectoryScene.to_html` for the page's layout.
    """
    payload = json.dumps([base64.b64encode(c.data).decode("ascii") for c in commands])
    viewer_js = _VIEWER_JS.read_text(encoding="utf-8")
    return _PAGE.format(viewer_js=viewer_js, commands=payload, legend=legend,
                        commands_id=_COMMANDS_ID, tree_id=_TREE_ID, css=_CSS)


def decode_static_html(page: str) -> list[dict[str, Any]]:
    """The meshcat commands embedded in a page written by :meth:`TrajectoryScene.to_html`."""
    match = re.search(rf'<script id="{_COMMANDS_ID}" type="application/json">(.*?)</script>',
                      page, re.S)
    if match is None:
        raise InputError("not an mm_fac static page: no embedded command list")
    return [umsgpack.unpackb(base64.b64decode(s)) for s in json.loads(match.group(1))]


_CSS = """
body { margin: 0; font-family: sans-serif; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#mm-fac-legend { position: absolute; left: 8px; top: 8px; max-width: 46vw; padding: 6px 10px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; font-size: 12px;
  line-height: 1.5; color: #222; }
.mmfac-title { font-weight: bold; font-size: 13px; }
.mmfac-dim { color: #666; }
.mmfac-swatch { display: inline-block; width: 10px; height: 10px; margin-right: 4px;
  border: 1px solid #444; }
.mmfac-bar { display: inline-block; width: 80px; height: 9px; vertical-align: middle;
  background: linear-gradient(to right, #440154, #3b528b, #21918c, #5ec962, #fde725); }
"""

_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>mm_fac trajectories</title>
<style>{css}</style></head>
<body>
<div id="meshcat-pane"></div>
{legend}
<script>
{viewer_js}
</script>
<script id="{commands_id}" type="application/json">{commands}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = JSON.parse(document.getElementById("{commands_id}").textContent);
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) bytes[j] = text.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
  var nodes = [];
  (function walk(node, prefix) {{
    for (var name in node.children) {{
      var path = prefix + "/" + name;
      nodes.push(path);
      walk(node.children[name], path);
    }}
  }})(viewer.scene_tree, "");
  var tree = document.createElement("script");
  tree.id = "{tree_id}";
  tree.type = "application/json";
  tree.textContent = JSON.stringify({{nodes: nodes,
    animation_duration: viewer.animator.duration}});
  document.body.appendChild(tree);
}})();
</script>
</body>
</html>
"""
