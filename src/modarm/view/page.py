"""The self-contained HTML page of the 3-D view: data and renderer inline, nothing fetched.

The page's Content-Security-Policy is ``default-src 'none'`` with the inline script and
style allowed by their SHA-256 hashes only: the browser itself refuses any request the page
might make (images, fonts, scripts, fetches, frames), and a script injected into the data
would not run. The data sits in a ``<script type="application/json">`` element (not
executed), with ``<`` escaped so that it cannot close the element.
"""

from __future__ import annotations

import base64
import hashlib
import html
import json
from importlib import resources

#: the renderer, package data beside this module
VIEWER_JS = "viewer.js"

_STYLE = """
html, body { margin: 0; height: 100%; font: 13px sans-serif; color: #222; }
body { display: flex; }
#panel { width: 270px; padding: 10px 12px; box-sizing: border-box; overflow-y: auto;
         border-right: 1px solid #ddd; background: #fafafa; }
#panel h1 { font-size: 14px; margin: 0 0 6px 0; }
#panel label { display: block; margin-top: 8px; font-weight: bold; }
#panel select, #panel input[type=range], #strip { width: 100%; box-sizing: border-box; }
#strip { height: 10px; display: block; margin-top: 2px; }
#title { margin: 4px 0 8px 0; }
#notes { color: #666; font-size: 11px; margin-top: 8px; }
#info { margin-top: 8px; }
#info.ok { color: #1a7f1a; }
#info.bad { color: #c0161b; font-weight: bold; }
#legend { margin-top: 12px; font-size: 11px; color: #444; }
#help { margin-top: 10px; font-size: 11px; color: #666; }
button { margin-top: 8px; }
#view { flex: 1; min-width: 0; height: 100%; display: block; cursor: grab; }
[hidden] { display: none !important; }
"""

_BODY = """
<div id="panel">
  <h1>modarm view</h1>
  <div id="title"></div>
  <div id="scene-row"><label for="scene">file</label><select id="scene"></select></div>
  <div id="design-controls">
    <label for="point">task point</label><select id="point"></select>
    <div id="failure-row"><label for="failure">failure (ROD postures)</label>
      <select id="failure"></select></div>
    <div id="value-row"><label for="value" id="value-label">frozen value</label>
      <input type="range" id="value" min="0" max="0" step="1" value="0">
      <canvas id="strip" width="200" height="10"></canvas></div>
  </div>
  <div id="trajectory-controls">
    <label for="sample" id="sample-label">sample</label>
    <input type="range" id="sample" min="0" max="0" step="1" value="0">
    <button id="play" type="button">play / pause</button>
    <div id="alternate-row"><label><input type="checkbox" id="alternate"> alternate
      trajectory after the failure</label></div>
  </div>
  <div id="info"></div>
  <button id="reset" type="button">reset view</button>
  <div id="legend">blue: links (tubes; bodies translucent where their volume is known);
    orange: joints, numbered from 1 along their axes; red: the frozen joint; grey:
    obstacles; triads: task frames Pk and the tool frame (x red, y green, z blue); green
    cells: fault tolerant samples of the FTWS, dark blue: its traced boundary; the strip
    under the slider: green where the ROD reaches the point, red where it misses.</div>
  <div id="help">drag: turn; shift-drag or right-drag: move; wheel: zoom</div>
  <div id="notes"></div>
</div>
<canvas id="view"></canvas>
"""


def viewer_js() -> str:
    """The renderer's source (package data ``modarm/view/viewer.js``).

    Raises
    ------
    ModarmError
        The file is not installed (a wheel built without it in the package data).
    """
    from modarm.errors import ModarmError

    try:
        return resources.files("modarm.view").joinpath(VIEWER_JS).read_text(encoding="utf-8")
    except OSError:
        raise ModarmError(f"modarm/view/{VIEWER_JS} is missing from this installation of "
                          "modarm (the package data of the 3-D view)") from None


def _sha256(text: str) -> str:
    return base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii")


def data_json(data: dict) -> str:
    """The page's data as JSON that cannot end its ``<script>`` element (``<`` escaped)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def page_html(data: dict, title: str = "modarm view") -> str:
    """The whole page for the view's data (``{"scenes": [...]}``, :mod:`modarm.view.scene`).

    Returns
    -------
    str
        One HTML document: its CSP, style, data and renderer inline.
    """
    js = viewer_js()
    csp = (f"default-src 'none'; script-src 'sha256-{_sha256(js)}'; "
           f"style-src 'sha256-{_sha256(_STYLE)}'; base-uri 'none'; form-action 'none'")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<meta http-equiv=\"Content-Security-Policy\" content=\"{csp}\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>"
            f"{_BODY}<script type=\"application/json\" id=\"modarm-data\">{data_json(data)}"
            f"</script>\n<script>{js}</script>\n</body>\n</html>\n")


__all__ = ["VIEWER_JS", "data_json", "page_html", "viewer_js"]
