"""A robot description file (URDF) as the user gives it: checked line by line, then prepared
for the kinematics (:func:`dualweld_sim.robots.urdf.load_robot`) and MuJoCo's URDF import.

:func:`check_urdf` refuses, with one line naming the file, the line and the element (an
:class:`InputError`, exit 2): malformed XML, an unexpanded xacro (``xacro:`` elements, ``${...}``
or ``$(...)`` substitutions), a NaN or infinite number in any numeric attribute, and a duplicate
joint or link name.

:func:`prepare_urdf` writes a working copy of the file (in a cache folder under the system's
temporary folder, keyed by content) in which

* the base-to-tool chain is chosen (``base_link`` default: the root link; ``tool_link``
  default: ``tool0`` when it ends the chain, else the single leaf below the deepest joint);
* every movable joint off that chain (passive, parallel-link or mimic joints of balancers and
  parallelograms, e.g. ABB IRB6640, Fanuc M-900) is held fixed at its zero position: the chain's
  kinematics do not depend on them, and the report names them;
* every mesh path is resolved: ``package://<pkg>/...`` through the package root (the folder of
  the ``package.xml`` naming ``<pkg>``, found by walking up from the URDF's folder, or
  ``package_path``), ``file://`` and paths relative to the URDF's folder; each mesh gets a
  unique file name in the cache (MuJoCo's URDF import keeps only file names), and meshes MuJoCo
  cannot read (COLLADA ``.dae``, ...) are converted to STL with trimesh.
"""
from __future__ import annotations

import hashlib
import math
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError

#: mesh formats MuJoCo reads itself; others are converted to STL with trimesh
MUJOCO_MESH_SUFFIXES = (".stl", ".obj", ".msh")
#: numeric attributes of URDF elements (checked for NaN / inf)
_NUMERIC: dict[str, tuple[str, ...]] = {
    "origin": ("xyz", "rpy"), "axis": ("xyz",),
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"), "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), "box": ("size",),
    "cylinder": ("radius", "length"), "sphere": ("radius",), "capsule": ("radius", "length"),
    "mesh": ("scale",), "mimic": ("multiplier", "offset"),
    "safety_controller": ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"),
    "calibration": ("rising", "falling"), "color": ("rgba",),
}
_XACRO_SUB = re.compile(r"\$\{|\$\(")
_CACHE = Path(tempfile.gettempdir()) / "dualweld_sim_urdf"


def _expand_hint(path: Path) -> str:
    out = f"{path.stem}_expanded.urdf" if path.suffix == ".urdf" else f"{path.stem}.urdf"
    return f"expand the file first (xacro {path.name} > {out})"


def _where(path: Path, line: int | None) -> str:
    return f"{path}:{line}" if line else str(path)


def _owner(el) -> str:
    """"joint 'j2'" / "link 'l1' <inertial>": the nearest joint or link enclosing ``el`` and
    the elements between them."""
    e, between = el.getparent(), []
    while e is not None:
        if e.tag in ("joint", "link") and e.get("name") is not None:
            return " ".join([f"{e.tag} {e.get('name')!r}"] + [f"<{t}>" for t in between[::-1]])
        between.append(e.tag)
        e = e.getparent()
    return "robot"


def _parse(path: Path):
    """The lxml tree of ``path`` (line numbers kept); InputError for malformed XML or xacro."""
    from lxml import etree

    try:
        return etree.parse(str(path), etree.XMLParser(remove_comments=True))
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno else None
        msg = str(exc.msg if hasattr(exc, "msg") else exc)
        if "xacro" in msg.lower():
            raise InputError(f"{_where(path, line)}: unexpanded xacro ({msg}); "
                             f"{_expand_hint(path)}") from None
        raise InputError(f"{_where(path, line)}: malformed XML: {msg}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read the robot description: {exc}") from None


def check_urdf(path: str | Path):
    """Check a URDF file line by line (module doc); returns its lxml tree."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"robot description {str(path)!r} does not exist")
    tree = _parse(path)
    root = tree.getroot()
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        tag = el.tag
        if "xacro" in tag or (el.prefix or "") == "xacro":
            raise InputError(f"{_where(path, el.sourceline)}: <{tag.split('}')[-1]}> is an "
                             f"unexpanded xacro element; {_expand_hint(path)}")
        for k, v in el.attrib.items():
            if _XACRO_SUB.search(v):
                raise InputError(f"{_where(path, el.sourceline)}: {_owner(el)} <{tag} {k}="
                                 f"\"{v}\"> is an unexpanded xacro substitution; "
                                 f"{_expand_hint(path)}")
        for k in _NUMERIC.get(tag, ()):
            v = el.get(k)
            if v is None:
                continue
            for tok in v.split():
                try:
                    x = float(tok)
                except ValueError:
                    continue  # malformed numbers are refused by the parser, naming the joint
                if not math.isfinite(x):
                    raise InputError(f"{_where(path, el.sourceline)}: {_owner(el)} <{tag} {k}="
                                     f"\"{v}\"> has a NaN or infinite value")
    if root.tag != "robot":
        raise InputError(f"{_where(path, root.sourceline)}: the root element is <{root.tag}>, "
                         "a URDF's is <robot>")
    for kind in ("link", "joint"):
        seen: dict[str, int] = {}
        for el in root.findall(kind):
            name = el.get("name")
            if name is None:
                raise InputError(f"{_where(path, el.sourceline)}: a <{kind}> without a name")
            if name in seen:
                raise InputError(f"{_where(path, el.sourceline)}: duplicate {kind} name "
                                 f"{name!r} (first at line {seen[name]})")
            seen[name] = el.sourceline
    return tree


# ---------------------------------------------------------------------------------------------
# Preparing the working copy
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PreparedUrdf:
    """The working copy of a URDF (module doc): ``path`` to give the parsers, the chain ends,
    the joints held fixed and where each mesh came from."""

    source: Path
    path: Path
    base_link: str | None
    tool_link: str | None
    held_fixed: tuple[str, ...] = ()
    #: mesh file name in the working copy -> the resolved original file
    meshes: dict[str, Path] = field(default_factory=dict)


def _package_name(folder: Path) -> str | None:
    """The <name> of folder/package.xml, or None."""
    f = folder / "package.xml"
    if not f.is_file():
        return None
    m = re.search(r"<name>\s*([^<\s]+)\s*</name>", f.read_text(errors="replace"))
    return m.group(1) if m else folder.name


def find_package(pkg: str, start: Path, package_path: Path | None = None) -> Path | None:
    """The root folder of ROS package ``pkg``: ``package_path`` (that package, or a folder of
    packages), else walking up from ``start`` (a package.xml naming ``pkg``, or a sibling
    package folder of that name)."""
    if package_path is not None:
        p = Path(package_path)
        if _package_name(p) == pkg or p.name == pkg:
            return p
        if (p / pkg).is_dir():
            return p / pkg
    for d in (start, *start.parents):
        if _package_name(d) == pkg:
            return d
        if _package_name(d / pkg) == pkg:
            return d / pkg
    return None


def resolve_uri(uri: str, urdf_dir: Path, package_path: Path | None = None) -> Path | None:
    """The file a URDF resource URI names (``package://``, ``file://`` or a relative path), or
    None when its package is not found."""
    if uri.startswith("package://"):
        pkg, _, rest = uri[len("package://"):].partition("/")
        root = find_package(pkg, urdf_dir, package_path)
        return None if root is None else root / rest
    if uri.startswith("file://"):
        return Path(uri[len("file://"):])
    p = Path(uri)
    return p if p.is_absolute() else urdf_dir / p


def _chain_links(root_el) -> tuple[dict, dict, str | None]:
    """parent joint element of each link, children joint elements of each link, root link."""
    links = [lk.get("name") for lk in root_el.findall("link")]
    parent: dict[str, object] = {}
    children: dict[str, list] = {n: [] for n in links}
    for j in root_el.findall("joint"):
        p, c = j.find("parent"), j.find("child")
        if p is None or c is None:
            continue
        parent[c.get("link")] = j
        children.setdefault(p.get("link"), []).append(j)
    roots = [n for n in links if n not in parent]
    return parent, children, roots[0] if len(roots) == 1 else None


def _movable(j) -> bool:
    return j.get("type") not in ("fixed", "floating", "planar", None)


def _choose_tool(parent: dict, children: dict, tool_link: str | None) -> str | None:
    """The tool link (module doc); None leaves the choice (and its message) to the parser."""
    if tool_link is not None:
        return tool_link

    def actuated(link: str) -> int:
        n = 0
        while link in parent:
            j = parent[link]
            n += _movable(j) and j.find("mimic") is None
            link = j.find("parent").get("link")
        return n

    leaves = [n for n, kids in children.items() if not kids]
    if not leaves:
        return None
    most = max(actuated(n) for n in leaves)
    best = [n for n in leaves if actuated(n) == most]
    for name in ("tool0", "flange"):
        if name in best:
            return name
    return best[0] if len(best) == 1 else None


def _mesh_file(src: Path, index: int, cache: Path, scale: str | None) -> tuple[str, bool]:
    """The working copy's file for mesh ``src``: a unique name in ``cache`` (a symlink, or an
    STL converted with trimesh); returns (file name, converted)."""
    digest = hashlib.sha1(f"{src.resolve()}:{src.stat().st_mtime_ns}".encode()).hexdigest()[:10]
    suffix = src.suffix.lower()
    convert = suffix not in MUJOCO_MESH_SUFFIXES
    name = f"m{index:03d}_{digest}_{src.stem}" + (".stl" if convert else suffix)
    dst = cache / name
    if dst.exists():
        return name, convert
    tmp = cache / f".{name}.{os.getpid()}"
    if convert:
        import trimesh

        try:
            mesh = trimesh.load(str(src), force="mesh", process=False)
        except Exception as exc:  # trimesh / pycollada raise many kinds
            raise InputError(f"{src}: cannot read mesh ({exc})") from None
        if not hasattr(mesh, "faces") or len(mesh.faces) == 0:
            raise InputError(f"{src}: the mesh has no triangles")
        mesh.export(str(tmp), file_type="stl")
    else:
        try:
            tmp.symlink_to(src.resolve())
        except OSError:
            import shutil
            shutil.copyfile(src, tmp)
    os.replace(tmp, dst)
    return name, convert


def prepare_urdf(path: str | Path, base_link: str | None = None, tool_link: str | None = None,
                 package_path: str | Path | None = None, meshes: bool = True) -> PreparedUrdf:
    """The checked working copy of a URDF (module doc). ``meshes=False`` drops every mesh
    geometry instead of resolving it (the kinematics need none)."""
    from lxml import etree

    path = Path(path).resolve() if Path(path).exists() else Path(path)
    tree = check_urdf(path)
    root_el = tree.getroot()
    parent, children, root = _chain_links(root_el)
    tool = _choose_tool(parent, children, tool_link)
    held: list[str] = []
    if tool is not None and tool in parent:
        on_path = set()
        link = tool
        while link in parent and link != base_link:
            j = parent[link]
            on_path.add(j.get("name"))
            link = j.find("parent").get("link")
        for j in root_el.findall("joint"):
            if _movable(j) and j.get("name") not in on_path:
                held.append(j.get("name"))
                j.set("type", "fixed")
                for sub in ("mimic", "axis", "limit", "dynamics", "safety_controller",
                            "calibration"):
                    for e in j.findall(sub):
                        j.remove(e)
    for kind in ("visual", "collision"):
        for el in root_el.iter(kind):
            el.attrib.pop("name", None)  # repeated "visual" / "collision" names: MuJoCo warns
            mats = el.findall("material")
            for extra in mats[1:] if kind == "visual" else mats:
                el.remove(extra)  # one material per visual (MuJoCo refuses repeats), none on
                                  # a collision
    pkg = None if package_path is None else Path(package_path)
    mesh_map: dict[str, Path] = {}
    key = hashlib.sha1(etree.tostring(root_el) + repr((str(path), base_link, tool,
                                                       str(pkg), meshes)).encode())
    cache = _CACHE / key.hexdigest()[:16]
    cache.mkdir(parents=True, exist_ok=True)
    k = 0
    for geom_el in root_el.iter("geometry"):
        for m in geom_el.findall("mesh"):
            if not meshes:
                # keep the element valid for the parsers: a tiny sphere in place of the mesh
                geom_el.remove(m)
                etree.SubElement(geom_el, "sphere", radius="0.001")
                continue
            uri = m.get("filename") or ""
            f = resolve_uri(uri, path.parent, pkg)
            if f is None:
                raise InputError(f"{_where(path, m.sourceline)}: {_owner(m)} mesh {uri!r}: "
                                 f"package {uri[10:].split('/')[0]!r} not found above "
                                 f"{path.parent} (give package_path)")
            if not f.is_file():
                raise InputError(f"{_where(path, m.sourceline)}: {_owner(m)} mesh {uri!r}: "
                                 f"file {f} does not exist")
            name, _ = _mesh_file(f, k, cache, m.get("scale"))
            k += 1
            m.set("filename", name)
            mesh_map[name] = f
    out = cache / path.name
    if not out.exists():
        tmp = cache / f".{path.name}.{os.getpid()}"
        tree.write(str(tmp), xml_declaration=True, encoding="utf-8")
        os.replace(tmp, out)
    return PreparedUrdf(source=path, path=out, base_link=base_link, tool_link=tool,
                        held_fixed=tuple(held), meshes=mesh_map)


__all__ = ["PreparedUrdf", "check_urdf", "find_package", "prepare_urdf", "resolve_uri"]
