"""CASPR's model files as a robot description (``cablesim import-caspr BODIES.xml CABLES.xml -o
ROBOT.toml``): a single-link spatial model, its bodies file giving the platform (a
``SPATIAL_EULER_XYZ`` joint whose ``q_initial`` is the start, level; mass, COM and the inertia
about the COM) and its cables file the cables of its default cable set (``cable_ideal``: the
anchor on link 0, world frame; the attachment on link 1, in the joint's frame or, with
``attachment_reference="com"``, from the COM; ``force_min`` / ``force_max``). Everything else is
refused with the element named: one link only, no other joint or cable type.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NoReturn

from cablesim.robots.cable.description import CableRobotDescription, DescriptionError, parse_description


def _fail(path: Path, what: str) -> NoReturn:
    raise DescriptionError(f"CASPR file {path}: {what}")


def _read(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except OSError as exc:
        _fail(path, f"cannot read it ({exc.__class__.__name__})")
    except ET.ParseError as exc:
        _fail(path, f"not XML ({exc})")


def _numbers(path: Path, element: ET.Element | None, tag: str, n: int) -> list[float]:
    if element is None or element.text is None:
        _fail(path, f"<{tag}> is missing")
    try:
        values = [float(v) for v in element.text.split()]
    except ValueError:
        _fail(path, f"<{tag}> {element.text.strip()!r} is not {n} numbers")
    if len(values) != n:
        _fail(path, f"<{tag}> has {len(values)} numbers, expected {n}")
    return values


def _number(path: Path, parent: ET.Element, tag: str) -> float:
    return _numbers(path, parent.find(tag), tag, 1)[0]


def _platform(path: Path) -> dict:
    root = _read(path)
    links = root.findall(".//link_rigid")
    if len(links) != 1:
        _fail(path, f"has {len(links)} <link_rigid>; a cable robot's platform is one link")
    link = links[0]
    joint = link.find("joint")
    if joint is None or joint.get("type") != "SPATIAL_EULER_XYZ":
        kind = None if joint is None else joint.get("type")
        _fail(path, f"<joint type={kind!r}>: only SPATIAL_EULER_XYZ (a free platform) is imported")
    try:
        q = [float(v) for v in (joint.get("q_initial") or "").split()]
    except ValueError:
        q = []
    if len(q) != 6:
        _fail(path, "<joint q_initial> needs six numbers (x y z and three angles)")
    if any(abs(a) > 1e-12 for a in q[3:]):
        _fail(path, "<joint q_initial> turns the platform; a description starts level")
    physical = link.find("physical")
    if physical is None:
        _fail(path, "<physical> is missing")
    inertia = physical.find("inertia")
    if inertia is None or inertia.get("ref", "com") != "com":
        _fail(path, '<inertia ref="com"> is missing (the inertia about the COM)')
    moments = [_number(path, inertia, k) for k in ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")]
    name = link.get("name") or path.stem.replace("_bodies", "")
    return {
        "name": name,
        "mass": _number(path, physical, "mass"),
        "com": _numbers(path, physical.find("com_location"), "com_location", 3),
        "inertia": moments,
        "start": q[:3],
    }


def _cables(path: Path, com: list[float]) -> list[dict]:
    root = _read(path)
    wanted = root.get("default_cable_set")
    sets = root.findall("cable_set")
    chosen = [s for s in sets if s.get("id") == wanted] if wanted else sets[:1]
    if not chosen:
        _fail(path, f"the default cable set {wanted!r} is not among its <cable_set>s")
    cables = []
    for element in chosen[0]:
        label = element.get("name", element.tag)
        if element.tag != "cable_ideal":
            _fail(path, f"{label}: <{element.tag}> is not imported (only cable_ideal)")
        props = element.find("properties")
        if props is None:
            _fail(path, f"{label}: <properties> is missing")
        ends = {}
        for attachment in element.findall("attachments/attachment"):
            link = (attachment.findtext("link") or "").strip()
            ends[link] = _numbers(path, attachment.find("location"), "location", 3)
        if set(ends) != {"0", "1"}:
            _fail(
                path, f"{label}: needs one attachment on link 0 (the frame) and one on link 1 (the platform)"
            )
        b = ends["1"]
        if element.get("attachment_reference", "joint") == "com":
            b = [x + c for x, c in zip(b, com, strict=True)]
        cables.append(
            {"anchor": ends["0"], "attachment": b,
             "tension": [_number(path, props, "force_min"), _number(path, props, "force_max")]}
        )  # fmt: skip
    return cables


def import_caspr(bodies: str | Path, cables: str | Path) -> CableRobotDescription:
    """The description of a CASPR bodies file and cables file, validated like any other."""
    bodies, cables = Path(bodies), Path(cables)
    platform = _platform(bodies)
    raw = {
        "name": platform.pop("name"),
        "source": f"CASPR model files {bodies.name} and {cables.name}",
        "platform": platform,
        "cable": _cables(cables, platform["com"]),
    }
    if not all(math.isfinite(v) for c in raw["cable"] for v in (*c["anchor"], *c["attachment"])):
        _fail(cables, "a location is not finite")
    return parse_description(raw, f"{bodies} + {cables}")
