"""The writer the model generators share (``scripts/gen_models.py``, ``gen_fdv8.py``,
``gen_urdf.py``): they hold each robot's numbers, this package turns them into text.

* :mod:`.fmt`: how numbers are printed (shortest round trip, six significant digits);
* :mod:`.frames`: rotations, quaternions, URDF roll-pitch-yaw, the standard-DH fixed part;
* :mod:`.prims`: solid primitives of a link (cylinders, capsules, boxes), their uniform-density
  mass properties and their visual twins (box faces flush with a cylinder cap pulled back);
* :mod:`.mjcf`: MJCF in the MuJoCo Menagerie layout (compiler, option, default classes, asset,
  worldbody as a body tree, contact, actuator, keyframe; the scene.xml that includes a model);
* :mod:`.urdf`: URDF links and joints of the same primitives;
* :mod:`.readme`: Markdown tables of the model READMEs;
* :mod:`.files`: writing a folder of generated files (and finding the stale ones).

It lives beside the scripts, not in ``dualweld_sim``: the package builds its run-time models
through ``mujoco.MjSpec`` (``robots.urdf_mjcf``, the cell builders) and never writes MJCF or URDF
text, so nothing here is shared with it. Lengths are metres, angles radians throughout.
"""
