"""A drawing of each gesture, as SVG: a small robot in the gesture's pose.

A domain may give its own drawings: `NAME.svg` for a gesture NAME in the directory `{domain file}.gestures/`
beside its domain file. Every other gesture is drawn here: its pose is read from words of its name (wave,
hello, bye, nod, yes, no, shake, arm, open, left, right, point, think, scratch, head, cross, back, sit, stand,
leg, success, failure, bow, shrug, beckon, wait, none), so that another domain's gestures get a fitting pose
too; a name with none of those words is a neutral pose with a mark of its own (the name's initials). The
figure is drawn facing the viewer, so the robot's right arm is on the viewer's left.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass
from pathlib import Path

Arm = tuple[float, float, float, float]
"""Elbow and hand, relative to the shoulder: x outward from the body, y down."""

DOWN: Arm = (4, 18, 6, 36)
UP: Arm = (10, -16, 16, -34)
WAVE: Arm = (16, -6, 14, -28)
OPEN: Arm = (16, 8, 34, 4)
POINT: Arm = (18, -2, 38, -6)
FORWARD: Arm = (12, 14, 30, 16)
CHIN: Arm = (10, 12, -10, -12)
HEAD_TOP: Arm = (16, -14, -4, -36)
CROSSED: Arm = (8, 16, -20, 12)
BEHIND: Arm = (2, 14, -4, 26)
BEHIND_HEAD: Arm = (18, -12, -6, -26)
SHRUG: Arm = (12, 10, 22, -4)


@dataclass(frozen=True)
class Pose:
    right: Arm = DOWN
    left: Arm = DOWN
    legs: str = "stand"
    """stand, sit, extended or crossed."""
    head: tuple[float, float] = (0, 0)
    """The head's offset (a drop, a bow)."""
    mark: str = ""
    """A sign beside the figure: wave, nod, shake, think, wait, up, down, none, or text."""
    behind: bool = False
    """The arms are behind the body (drawn dashed)."""


def pose_of(name: str) -> Pose:
    """The pose a gesture's name reads as (see the module docstring)."""
    words = set(re.findall(r"[a-z]+", re.sub(r"(?<=[a-z])(?=[A-Z])", " ", name).lower()))

    def has(*found: str) -> bool:
        return any(word in words for word in found)

    if has("none"):
        return Pose(mark="none")
    if has("bye", "goodbye", "farewell"):
        return Pose(right=WAVE, left=WAVE, mark="wave")
    if has("hello", "wave", "hi"):
        return Pose(right=WAVE, mark="wave")
    if (has("nod") and has("no")) or (has("shake") and has("head")):
        return Pose(mark="shake")
    if has("nod", "yes"):
        return Pose(mark="nod")
    if has("hand") and has("shake"):
        return Pose(right=FORWARD)
    if has("success", "triumph", "cheer"):
        return Pose(right=UP, left=UP, mark="up")
    if has("failure", "sad"):
        return Pose(right=(2, 18, 8, 34), left=(2, 18, 8, 34), head=(0, 6), mark="down")
    if has("think", "thinking"):
        return Pose(right=CHIN, mark="think")
    if has("scratch", "scratching"):
        return Pose(right=HEAD_TOP, mark="think")
    if has("sit", "seated", "sits"):
        legs = "extended" if has("extended") else "crossed" if has("crossed") else "sit"
        return Pose(legs=legs, mark="down" if has("sit") and not has("seated") else "")
    if has("stand", "standing"):
        if has("crossed") and has("arms"):
            return Pose(right=CROSSED, left=CROSSED)
        if has("head"):
            return Pose(right=BEHIND_HEAD, left=BEHIND_HEAD)
        if has("back"):
            return Pose(right=BEHIND, left=BEHIND, behind=True)
        return Pose(mark="up")
    if has("point", "pointing"):
        return Pose(left=POINT) if has("left") else Pose(right=POINT)
    if has("open"):
        if has("left"):
            return Pose(left=OPEN)
        if has("right"):
            return Pose(right=OPEN)
        return Pose(right=OPEN, left=OPEN)
    if has("bow"):
        return Pose(head=(0, 8), mark="down")
    if has("shrug"):
        return Pose(right=SHRUG, left=SHRUG, head=(0, 2))
    if has("beckon", "come"):
        return Pose(right=(16, 6, 28, -6), mark="wave")
    if has("wait", "still"):
        return Pose(mark="wait")
    initials = "".join(part[0] for part in re.findall(r"[A-Z][a-z]*|[a-z]+|\d+", name))[:3].upper()
    return Pose(right=OPEN, mark=initials or "?")


INK, FACE, ACCENT = "#23395b", "#f4f1ea", "#3e8e7e"


def drawing(name: str, description: str = "", *, own: Path | None = None) -> str:
    """The SVG of the gesture `name`: the domain's own file `own/NAME.svg` if there is one, else drawn."""
    if own is not None:
        given = own / f"{name}.svg"
        if given.is_file():
            return given.read_text(encoding="utf-8")
    pose = pose_of(name)
    cx, neck, hip = 60.0, 56.0, 96.0
    head_x, head_y = cx + pose.head[0], 34 + pose.head[1]
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 120 150" role="img" '
        f'aria-label="{html.escape(name)}">',
        f"<title>{html.escape(name + (': ' + description if description else ''))}</title>",
        f'<g fill="none" stroke="{INK}" stroke-width="4.5" stroke-linecap="round" stroke-linejoin="round">',
    ]
    parts += _legs(pose.legs, cx, hip)
    parts.append(f'<rect x="{cx - 15}" y="{neck}" width="30" height="{hip - neck}" rx="8" fill="{FACE}"/>')
    for side, arm in ((-1, pose.right), (1, pose.left)):
        sx = cx + side * 15
        ex, ey, hx, hy = arm
        dash = ' stroke-dasharray="3 5"' if pose.behind else ""
        points = f"{sx},{neck + 4} {sx + side * ex},{neck + 4 + ey} {sx + side * hx},{neck + 4 + hy}"
        parts.append(f'<polyline points="{points}"{dash}/>')
        parts.append(f'<circle cx="{sx + side * hx}" cy="{neck + 4 + hy}" r="3.5" fill="{INK}"/>')
    parts.append(f'<line x1="{head_x}" y1="{head_y + 14}" x2="{cx}" y2="{neck}"/>')
    parts.append(f'<rect x="{head_x - 16}" y="{head_y - 16}" width="32" height="28" rx="10" fill="{FACE}"/>')
    parts.append(f'<circle cx="{head_x - 6}" cy="{head_y - 3}" r="2.6" fill="{ACCENT}" stroke="none"/>')
    parts.append(f'<circle cx="{head_x + 6}" cy="{head_y - 3}" r="2.6" fill="{ACCENT}" stroke="none"/>')
    parts += _mark(pose, head_x, head_y, cx - 15 - pose.right[2])
    parts.append("</g></svg>")
    return "\n".join(parts)


_LEGS = {"stand": ((-4, 36),), "extended": ((-34, 8),), "crossed": ((28, 18),), "sit": ((-6, 14), (-6, 30))}
"""Each kind of legs: the left leg's points after the hip, as offsets from it (the right leg mirrors them)."""


def _legs(kind: str, cx: float, hip: float) -> list[str]:
    legs = []
    for x, side in ((cx - 7, 1), (cx + 7, -1)):
        points = " ".join(f"{x + side * dx},{hip + dy}" for dx, dy in _LEGS[kind])
        legs.append(f'<polyline points="{x},{hip} {points}"/>')
    seat = f'<line x1="{cx - 26}" y1="{hip + 4}" x2="{cx + 26}" y2="{hip + 4}" stroke="{ACCENT}"/>'
    return legs if kind == "stand" else [seat, *legs]


def _mark(pose: Pose, x: float, y: float, hand_x: float) -> list[str]:
    line = f'stroke="{ACCENT}" stroke-width="3"'
    mark = pose.mark
    if mark == "wave":
        return [
            f'<path d="M{hand_x - 12},{y - 18} q-6,8 0,16" {line}/>',
            f'<path d="M{hand_x - 19},{y - 22} q-7,12 0,24" {line}/>',
        ]
    if mark == "nod":
        return [f'<path d="M{x + 24},{y - 12} v18 m-5,-5 l5,5 l5,-5" {line}/>']
    if mark == "shake":
        return [f'<path d="M{x - 14},{y - 26} h28 m-24,-4 l-4,4 l4,4 m20,-8 l4,4 l-4,4" {line}/>']
    if mark == "think":
        return [
            f'<circle cx="{x + 24}" cy="{y - 20}" r="3" {line}/>',
            f'<circle cx="{x + 31}" cy="{y - 30}" r="5" {line}/>',
        ]
    if mark == "wait":
        return [
            f'<circle cx="{x + 22 + 7 * i}" cy="{y - 22}" r="1.8" fill="{ACCENT}" stroke="none"/>'
            for i in range(3)
        ]
    if mark == "up":
        return [f'<path d="M{x + 36},{y + 40} v-20 m-5,5 l5,-5 l5,5" {line}/>']
    if mark == "down":
        return [f'<path d="M{x + 36},{y + 20} v20 m-5,-5 l5,5 l5,-5" {line}/>']
    if mark == "none":
        return [f'<line x1="14" y1="136" x2="106" y2="14" stroke="{ACCENT}" stroke-width="3" opacity="0.6"/>']
    if mark:
        return [
            f'<text x="{x + 30}" y="{y - 18}" font-family="sans-serif" font-size="13" fill="{ACCENT}" '
            f'stroke="none" text-anchor="middle">{html.escape(mark)}</text>'
        ]
    return []


def poses_differ(names: list[str]) -> bool:
    """Whether every name of `names` is drawn in a pose of its own."""
    return len({pose_of(n) for n in names}) == len(names)
