"""The interactive 3-D view of a pass, ``pass.html``: one self-contained file (three.js
inlined) with the whole cell from the compiled MuJoCo model, the motion on a timeline, the
bead as it is laid and the seam samples coloured by the checks (:mod:`.page`)."""
from .page import read_view_data, write_pass_html

__all__ = ["read_view_data", "write_pass_html"]
