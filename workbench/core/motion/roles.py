"""Skeleton roles from the body, names as hints: which joint is the right hand, the left knee, the head.

The body decides. The tree's five limbs are its five farthest ends, taken one after another (each the
farthest, along the bones, from the limbs already taken): two of them leave the body where the spine
starts (the legs), two leave the spine higher up as twins, bone for bone (the arms), and the fifth is
the head. Along each limb, the upper arm and forearm (thigh and shin) are the outermost pair of its
longest bones, so a clavicle, a hand or a foot is not taken for them. The recording's frames say which
way is up (the head above the feet), where the neck is (at shoulder height) and which side is left (the
toes and knees point forward, and forward is the hip-to-hip line crossed with the spine). Names, in any
common convention, only confirm; where they disagree, the body wins and the result says so.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SkeletonError
from ..fk import forward_kinematics

SIDES = ("right", "left")
#: a side's roles from the spine outwards; clavicle and toes only where the skeleton has them
SIDE_PARTS = ("clavicle", "shoulder", "elbow", "hand", "hip", "knee", "foot", "toes")
ROLES = ("root", "pelvis", "spine", "chest", "neck", "head") + tuple(f"{s}_{p}" for s in SIDES for p in SIDE_PARTS)
#: the roles every humanoid has, each on a joint of its own
COMMON_NAMES = (
    "root",
    "right_shoulder",
    "right_hand",
    "left_hand",
    "right_foot",
    "left_foot",
    "head",
    "left_shoulder",
    "neck",
    "right_elbow",
    "left_elbow",
    "right_hip",
    "left_hip",
    "right_knee",
    "left_knee",
)
_ROLE_FILE_HINT = '--roles roles.json holding {{"{role}": "JointName", ...}}, or load_motion(..., roles=...)'
_FRAMES = 600  # frames sampled from the recording: plenty for the mean pose
_LONG = 0.65  # a limb's upper arm and forearm (thigh and shin) are longer than this share of its longest bone,
#               a hand's, a foot's and most clavicles shorter (CMU's forearm: 0.70 of its upper arm)


@dataclass(frozen=True, eq=False)
class Roles:
    """Which of a skeleton's own points plays each role (`ROLES`), how that was found, and the
    recording's up axis (``"+Y"``, ``"+Z"``...) before it was turned to +Y.

    ``how[role]`` is ``"body"``, ``"body, names agree"``, ``"names say X, body says Y"`` (the body's
    choice stands), ``"names (the body cannot tell left from right)"`` or ``"role file"``.
    """

    joints: dict[str, str]
    how: dict[str, str]
    up: str = "+Y"

    def aliases(self) -> dict[str, str]:
        """Common name → own name, each point under its first role only (the pelvis is usually the root)."""
        out: dict[str, str] = {}
        for role in ROLES:
            if role in self.joints and self.joints[role] not in out.values():
                out[role] = self.joints[role]
        return out

    def report(self) -> str:
        """The role table, one role a line: role, joint, how it was found."""
        rows = [(role, self.joints[role], self.how[role]) for role in ROLES if role in self.joints]
        width = max(len(joint) for _, joint, _ in rows)
        return "\n".join(f"{role:<15} {joint:<{width}}  {how}" for role, joint, how in rows)


# ---- names: side marks and part words in any convention -------------------------------------------

_PART_WORDS = {
    "clavicle": ("clavicle", "clav", "collar", "collarbone"),
    "shoulder?": ("shoulder",),  # the clavicle where that side also has an upper arm by name, else the upper arm
    "shoulder": ("upperarm", "uparm", "arm", "humerus", "shldr", "uarm"),
    "elbow": ("forearm", "lowerarm", "elbow", "radius", "farm"),
    "hand": ("hand", "wrist", "palm"),
    "hip?": ("hip",),  # the pelvis bone where that side also has a thigh by name, else the thigh
    "hip": ("thigh", "upleg", "upperleg", "femur", "uleg"),
    "knee": ("shin", "leg", "lowerleg", "calf", "knee", "tibia"),
    "foot": ("foot", "ankle"),
    "toes": ("toe", "toes", "toebase", "ball"),
    "pelvis": ("pelvis", "hips", "root"),  # and "hip" without a side
    "spine": ("spine", "lowerback", "back", "abdomen", "ab", "chest", "upperchest", "torso", "thorax", "waist"),
    "neck": ("neck",),
    "head": ("head",),
}
_PART_OF = {word: part for part, words in _PART_WORDS.items() for word in words}
_SIDE_WORDS = {"left": "left", "l": "left", "lft": "left", "right": "right", "r": "right", "rt": "right", "rgt": "right"}
_NOISE = {"mixamorig", "bip", "def", "org", "mch", "jnt", "joint", "bone"}
_TOKEN = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")


def side_and_key(name: str) -> tuple[str | None, str]:
    """The side a name marks (``"left"``, ``"right"`` or None) and the rest of it, normalised.

    Side marks: Left/Right, L/R or l/r as a word, prefix or suffix, joined by ``_ . - :``, a space or
    camelCase ("UpperArm_R", "upper_arm.L", "mixamorig:LeftArm", "Bip01 L Thigh", "lShldr", "hand_r",
    "RUArm"); a lone letter only beside a word ("L5", a vertebra, has no side).
    """
    tokens = [t for chunk in re.split(r"[^A-Za-z0-9]+", name.rsplit(":", 1)[-1]) for t in _TOKEN.findall(chunk)]
    if tokens and tokens[0][:1] in "LR" and tokens[0].isupper() and 2 <= len(tokens[0]) <= 3 and len(tokens) > 1:
        tokens = [tokens[0][0], tokens[0][1:].lower() + tokens[1].lower()] + tokens[2:]  # OptiTrack "RUArm"
    words = [t.lower() for t in tokens if not t.isdigit() and t.lower() not in _NOISE]
    side = None
    for i, word in enumerate(words):
        others = words[:i] + words[i + 1 :]
        if word in _SIDE_WORDS and (len(word) > 1 or any(len(w) > 1 for w in others)):
            side, words = _SIDE_WORDS[word], others
            break
    if side is None and len(words) == 1:  # glued: "lefthand", "lhumerus", "rhand"
        word = words[0]
        for mark in ("left", "right"):
            if word.startswith(mark) and len(word) > len(mark):
                return mark, word[len(mark) :]
        if word[:1] in "lr" and word[1:] in _PART_OF:
            return _SIDE_WORDS[word[0]], word[1:]
    return side, "".join(words)


def _name_roles(names) -> dict[str, list[str]]:
    """Role → the points whose names claim it."""
    parsed = {name: side_and_key(name) for name in names}
    parts = {name: _PART_OF.get(key) for name, (_, key) in parsed.items()}
    claims: dict[str, list[str]] = {}
    for name, (side, _) in parsed.items():
        part = "pelvis" if parts[name] == "hip?" and side is None else parts[name]
        same_side = [n for n in names if parsed[n][0] == side]
        if part == "shoulder?":
            part = "clavicle" if any(parts[n] == "shoulder" for n in same_side) else "shoulder"
        if part == "hip?":
            part = None if any(parts[n] == "hip" for n in same_side) else "hip"
        if part is None:
            continue
        if side in SIDES and part in SIDE_PARTS:
            claims.setdefault(f"{side}_{part}", []).append(name)
        elif side is None and part == "pelvis":
            claims.setdefault("root", []).append(name)
            claims.setdefault("pelvis", []).append(name)
        elif side is None and part == "spine":
            claims.setdefault("spine", []).append(name)
            claims.setdefault("chest", []).append(name)
        elif side is None and part in ("neck", "head"):
            claims.setdefault(part, []).append(name)
    return claims


def _confirm(joints: dict[str, str], claims: dict[str, list[str]]) -> dict[str, str]:
    how = {}
    for role, joint in joints.items():
        named = claims.get(role, [])
        if joint in named:
            how[role] = "body, names agree"
        elif len(named) == 1:
            how[role] = f"names say {named[0]}, body says {joint}"
        else:
            how[role] = "body"
    return how


# ---- the body -------------------------------------------------------------------------------------


class _NotFound(Exception):
    """What of the body could not be made out, a role a role file would give, and why."""

    def __init__(self, what, role, reason):
        super().__init__(reason)
        self.what, self.role, self.reason = what, role, reason


class _WrongUp(Exception):
    """An up axis given by the user along which the recording's body does not stand."""

    def __init__(self, given, found):
        super().__init__(given, found)
        self.given, self.found = given, found


class _Tree:
    """A skeleton's tree: children, and the bone length from the root to every point."""

    def __init__(self, skeleton):
        self.skeleton = s = skeleton
        self.n = len(s.names)
        self.length = np.linalg.norm(s.offsets, axis=1)
        self.length[0] = 0.0
        self.eps = 1e-6 * max(self.length.max(), 1e-12)
        self.children = [[] for _ in range(self.n)]
        self.depth = np.zeros(self.n)
        for i in range(1, self.n):
            self.children[s.parents[i]].append(i)
            self.depth[i] = self.depth[s.parents[i]] + self.length[i]

    def path(self, i) -> list[int]:
        """Points from the root to ``i``."""
        out = [i]
        while self.skeleton.parents[out[-1]] >= 0:
            out.append(self.skeleton.parents[out[-1]])
        return out[::-1]

    def below(self, top, end) -> list[int]:
        """The points after ``top`` on the way down to ``end``."""
        path = self.path(end)
        return path[path.index(top) + 1 :]

    def lca(self, *points) -> int:
        """The last point the paths from the root to all ``points`` share."""
        paths = [self.path(p) for p in points]
        common = 0
        for column in zip(*paths):
            if len(set(column)) > 1:
                break
            common = column[0]
        return common

    def distance(self, a, b) -> float:
        """Bone length along the tree from ``a`` to ``b``."""
        return self.depth[a] + self.depth[b] - 2 * self.depth[self.lca(a, b)]

    def farthest_below(self, i) -> int:
        """The point below ``i`` farthest from it along the bones (a foot's toe tip, the top of the head)."""
        best, stack = i, [i]
        while stack:
            p = stack.pop()
            if self.depth[p] > self.depth[best]:
                best = p
            stack += self.children[p]
        return best


class _Body(_Tree):
    """The tree and a sample of the recording's poses (positions in the file's own axes)."""

    def __init__(self, skeleton, rotations):
        super().__init__(skeleton)
        rotations = np.asarray(rotations, dtype=np.float64)
        self.rotations = rotations[:: max(1, len(rotations) // _FRAMES)]
        self.pos = forward_kinematics(self.rotations, skeleton.offsets, skeleton.parents)
        turned = np.abs(np.einsum("tjk,jk->tj", self.rotations, self.rotations[0]))  # cos of half the turn
        self.moving = np.zeros(self.n, bool)
        self.moving[: skeleton.n_joints] = (turned < np.cos(5e-5)).any(axis=0)

    def limb_ends(self) -> list[int]:
        """Up to five leaves, each the farthest (along the bones) from the limbs taken before it."""
        on_limb = np.zeros(self.n, bool)
        on_limb[0] = True
        leaves = [i for i in range(self.n) if not self.children[i]]
        ends = []

        def reach(leaf):
            i = leaf
            while not on_limb[i]:
                i = self.skeleton.parents[i]
            return self.depth[leaf] - self.depth[i]

        for _ in range(5):
            best = max((leaf for leaf in leaves if leaf not in ends), key=reach, default=None)
            if best is None or reach(best) <= self.eps:
                break
            ends.append(best)
            on_limb[self.path(best)] = True
        return ends

    def mean(self, i):
        """The mean position of point ``i`` over the sampled frames."""
        return self.pos[:, i].mean(axis=0)

    def limb(self, top, end, kind):
        """Roles along one arm or leg: the points after ``top`` down to ``end``, joined where they coincide."""
        chain = self.below(top, end)
        stations = [chain[0]] + [p for p in chain[1:] if self.length[p] > self.eps]
        bones = np.array([self.length[p] for p in stations[1:]])
        joint = "elbow" if kind == "arm" else "knee"
        if len(bones) < 2:
            raise _NotFound(
                joint + "s", "right_" + joint, f"the limb ending at {self.skeleton.names[end]!r} has fewer than two bones"
            )
        long = bones >= _LONG * bones.max()  # the upper arm and forearm (thigh and shin), and perhaps a clavicle
        candidates = [k for k in range(1, len(stations) - 1) if long[k - 1] and long[k]]
        if not candidates:
            raise _NotFound(
                joint + "s", "right_" + joint, f"the limb ending at {self.skeleton.names[end]!r} has no two long bones in a row"
            )
        k = candidates[-1]  # the outermost pair of long bones
        at = (
            {"clavicle": k - 2, "shoulder": k - 1, "elbow": k, "hand": k + 1}
            if kind == "arm"
            else {"hip": k - 1, "knee": k, "foot": k + 1, "toes": k + 2}
        )
        roles = {part: stations[i] for part, i in at.items() if 0 <= i < len(stations)}
        if "toes" in roles and roles["toes"] >= self.skeleton.n_joints:
            del roles["toes"]  # the foot's end is a site: no toe joint
        return roles

    def find(self, up: str | None):
        """Role → point index, the up axis, and whether the sides came from the names."""
        base, legs, arms, head_end = self.limbs()
        pelvis, chest = self.lca(*legs), self.lca(*arms)
        leg_roles = [self.limb(pelvis, e, "leg") for e in legs]
        arm_roles = [self.limb(chest, e, "arm") for e in arms]
        leg = np.mean([self.distance(r["hip"], r["knee"]) + self.distance(r["knee"], r["foot"]) for r in leg_roles])
        up = self.up_axis(base, pelvis, legs, head_end, leg, up)
        u = _axis_vector(up)

        # the neck is where the arms leave the spine if that is at shoulder height (3ds Max's Biped hangs
        # its clavicles from the neck), else the next joint up; the head is the last joint above it that
        # moves (not an exporter's still "HeadTop_End"), or the head's end where there is none (DeepMimic)
        head_path = self.below(base, head_end)
        after = [p for p in head_path[head_path.index(chest) + 1 :] if p < self.skeleton.n_joints]
        shoulders = np.mean([self.mean(r["shoulder"]) @ u for r in arm_roles])
        height = leg + self.distance(pelvis, head_end)
        neck = chest if not after or self.mean(chest) @ u >= shoulders - 0.02 * height else after[0]
        above = [
            p
            for p in head_path[head_path.index(neck) + 1 :]
            if p < self.skeleton.n_joints and (self.moving[p] or not self.moving.any())
        ]
        spine = [p for p in head_path[: head_path.index(neck)] if p < self.skeleton.n_joints]

        left_first, by_names = self.left_first(leg_roles, neck, pelvis)
        legs_lr = leg_roles if left_first else leg_roles[::-1]
        lateral = self.mean(legs_lr[0]["hip"]) - self.mean(legs_lr[1]["hip"])
        left_arm_first = (self.mean(arm_roles[0]["shoulder"]) - self.mean(arm_roles[1]["shoulder"])) @ lateral > 0
        arms_lr = arm_roles if left_arm_first else arm_roles[::-1]

        roles = {"root": 0, "pelvis": pelvis, "neck": neck, "head": above[-1] if above else head_end}
        if spine:
            roles.update(spine=spine[0], chest=spine[-1])
        for side, leg_parts, arm_parts in (("left", legs_lr[0], arms_lr[0]), ("right", legs_lr[1], arms_lr[1])):
            roles.update({f"{side}_{part}": point for part, point in {**leg_parts, **arm_parts}.items()})
        return roles, up, by_names

    def limbs(self):
        """Where the limbs meet, the two legs' ends, the two arms' ends and the head's end."""
        names = self.skeleton.names
        ends = self.limb_ends()
        if len(ends) < 5:
            found = ", ".join(names[e] for e in ends) or "none"
            raise _NotFound(
                "head, hands and feet",
                "left_hand",
                f"the tree has {len(ends)} limb end(s) ({found}); a body has five: head, hands and feet",
            )
        base = self.lca(*ends)
        groups: dict[int, list[int]] = {}
        for e in ends:
            groups.setdefault(self.below(base, e)[0], []).append(e)
        upper = next((g for g in groups.values() if len(g) == 3), None)
        if upper is None or sorted(len(g) for g in groups.values()) not in ([1, 1, 3], [2, 3]):
            raise _NotFound(
                "legs and arms",
                "left_hip",
                f"its limbs ({', '.join(names[e] for e in ends)}) do not leave "
                f"the body as two legs and a spine with two arms and a head do",
            )
        pairs = [(a, b) for i, a in enumerate(upper) for b in upper[i + 1 :]]
        arms = min(pairs, key=lambda ab: self.mismatch(*ab))  # twins, bone for bone
        head_end = next(e for e in upper if e not in arms)
        chest = self.lca(*arms)
        if chest not in self.path(head_end):
            raise _NotFound(
                "arms",
                "left_shoulder",
                f"the two arm-like limbs ({names[arms[0]]}, {names[arms[1]]}) meet "
                f"at {names[chest]!r}, not on the way from the pelvis to the head",
            )
        return base, [e for e in ends if e not in upper], list(arms), head_end

    def up_axis(self, base, pelvis, legs, head_end, leg, given: str | None = None) -> str:
        """The axis the head is above the feet along, on average; refused where the body does not stand. An
        axis ``given`` is taken as it is (a crawl stands along no axis as clearly as a dance does), unless the
        body would stand on its head."""

        def stands(axis: str) -> bool:
            u = _axis_vector(axis)
            feet = np.mean([(self.pos[:, e] - self.pos[:, pelvis]) @ u for e in legs]) / leg
            head = ((self.pos[:, head_end] - self.pos[:, base]) @ u).mean() / self.distance(base, head_end)
            return feet <= -0.4 and head >= 0.4

        found = _nearest_axis((self.pos[:, head_end] - 0.5 * (self.pos[:, legs[0]] + self.pos[:, legs[1]])).mean(axis=0))
        if given is not None:
            if stands(("-" if given[0] == "+" else "+") + given[1]):
                raise _WrongUp(given, found)
            return given
        if not stands(found):
            raise _NotFound(
                "up axis",
                "head",
                f"it does not stand: with {found} up, its feet are not below its hips or its "
                f"head not above them (a quadruped? a person lying down? then give the up "
                f"axis: --up, load_motion(up=...))",
            )
        return found

    def mismatch(self, a, b) -> float:
        """How unlike two limbs are, bone by bone from where they meet (twin arms: nearly 0)."""
        top = self.lca(a, b)
        la = [self.length[p] for p in self.below(top, a) if self.length[p] > self.eps]
        lb = [self.length[p] for p in self.below(top, b) if self.length[p] > self.eps]
        n = max(len(la), len(lb))
        la, lb = np.pad(la, (0, n - len(la))), np.pad(lb, (0, n - len(lb)))
        return float(np.abs(la - lb).sum() / (la.sum() + lb.sum()))

    def left_first(self, legs, neck, pelvis) -> tuple[bool, bool]:
        """Whether the first leg is the left one, and whether only the names could tell."""
        lateral = self.pos[:, legs[0]["hip"]] - self.pos[:, legs[1]["hip"]]
        forward = np.cross(lateral, self.pos[:, neck] - self.pos[:, pelvis])  # if the first leg is the left
        forward /= np.maximum(np.linalg.norm(forward, axis=1, keepdims=True), 1e-12)
        votes = []
        for leg in legs:
            hip, knee, foot = (self.pos[:, leg[p]] for p in ("hip", "knee", "foot"))
            toe = self.pos[:, self.farthest_below(leg["foot"])] - foot
            bend = knee - 0.5 * (hip + foot)
            size = np.linalg.norm(knee - hip, axis=1, keepdims=True)
            votes.append(np.einsum("ti,ti->t", toe, forward) / np.maximum(np.linalg.norm(toe, axis=1), 1e-12))
            votes.append(np.einsum("ti,ti->t", bend, forward) / size[:, 0])
        vote = float(np.mean(votes))
        if abs(vote) >= 0.05:
            return vote > 0, False
        marks = [side_and_key(self.skeleton.names[p])[0] for p in legs[0].values()]
        if "left" in marks or "right" in marks:
            return marks.count("left") > marks.count("right"), True
        raise _NotFound(
            "left and right",
            "left_hip",
            "neither its poses (the feet point nowhere in particular) nor its names tell left from right",
        )


def read_role_file(path) -> dict[str, str]:
    """A role file: a JSON object of role → own joint name, e.g. ``{"right_hand": "Hand_R"}``."""
    try:
        data = json.loads(Path(path).read_text())
    except OSError as exc:
        raise SkeletonError(f"{path}: cannot read the role file: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SkeletonError(f"{path}: the role file is not JSON: {exc}") from None
    if not isinstance(data, dict) or not all(isinstance(v, str) for v in data.values()):
        raise SkeletonError(f'{path}: a role file is a JSON object of role → joint name, e.g. {{"right_hand": "Hand_R"}}')
    return data


def find_roles(skeleton, rotations, given=None, up: str | None = None, source: str = "") -> Roles:
    """The roles of a skeleton's points, from the body in ``rotations (T, J, 4)`` and confirmed by the names.

    Parameters
    ----------
    given : role → own point name, or the path of a JSON role file of them; these override the body
    up : the recording's up axis (``"+Y"``, ``"+Z"``, ...) if known; None: found from the poses
    source : the recording, for messages

    Examples
    --------
    >>> import workbench as wb
    >>> wb.load_motion("deepmimic:dance_a").roles.joints["right_hand"]
    'right_wrist'
    """
    where = str(given) if isinstance(given, (str, Path)) else "roles="
    given = read_role_file(given) if isinstance(given, (str, Path)) else dict(given or {})
    for role, joint in given.items():
        if role not in ROLES:
            raise SkeletonError(f"{where}: unknown role {role!r}; roles: {', '.join(ROLES)}")
        if joint not in skeleton.names:
            raise SkeletonError(
                f"{where}: role {role!r} names {joint!r}, which {source or 'this skeleton'} does not have; "
                f"joints: {', '.join(skeleton.names)}"
            )
    body = _Body(skeleton, rotations)
    try:
        found, up, by_names = body.find(up)
        joints = {role: skeleton.names[i] for role, i in found.items()}
        how = _confirm(joints, _name_roles(skeleton.names))
        if by_names:
            how.update({r: "names (the body cannot tell left from right)" for r in joints if r.startswith(SIDES)})
    except _WrongUp as exc:
        raise SkeletonError(
            f"{source}: up axis {exc.given} makes no sense here: with {exc.given} up the dancer stands on its "
            f"head; its poses stand along {exc.found} (give --up {exc.found} or auto, load_motion(up=...))"
        ) from None
    except _NotFound as exc:
        missing = [r for r in ROLES if r in COMMON_NAMES and r not in given and r != "root"]
        if missing:
            role = exc.role if exc.role not in given else missing[0]
            raise SkeletonError(
                f"{source}: not humanoid enough to find its {exc.what}: {exc.reason}; name "
                f"{', '.join(missing)} in a role file ({_ROLE_FILE_HINT.format(role=role)})"
            ) from None
        joints, how = {"root": skeleton.names[0]}, {"root": "body"}
        if up is None:  # the head above the feet
            up = _nearest_axis(
                (body.pos[:, skeleton.index(given["head"])] - body.pos[:, skeleton.index(given["right_foot"])]).mean(0)
            )
    joints.update(given)
    how.update({role: "role file" for role in given})
    return Roles(joints, how, up)


def body_height(skeleton, roles=None) -> float | None:
    """The body's height along its bones, in the skeleton's unit: hip to knee to foot, plus pelvis to the
    head's end. None when the roles it needs are not known. ``roles``: role → own name (default: the
    skeleton's aliases, where a pelvis that is the root goes by "root")."""
    roles = skeleton.aliases if roles is None else roles
    needed = [f"{s}_{p}" for s in SIDES for p in ("hip", "knee", "foot")] + ["head"]
    if not all(r in roles for r in needed) or not ("pelvis" in roles or "root" in roles):
        return None
    tree, index = _Tree(skeleton), {name: i for i, name in enumerate(skeleton.names)}
    hip, knee, foot = ([index[roles[f"{s}_{p}"]] for s in SIDES] for p in ("hip", "knee", "foot"))
    leg = np.mean([tree.distance(h, k) + tree.distance(k, f) for h, k, f in zip(hip, knee, foot)])
    pelvis = index[roles.get("pelvis", roles.get("root"))]
    return float(leg + tree.distance(pelvis, tree.farthest_below(index[roles["head"]])))


def _nearest_axis(vector) -> str:
    """The signed world axis nearest a vector: "+Y", "-Z"..."""
    axis = int(np.abs(vector).argmax())
    return ("+" if vector[axis] > 0 else "-") + "XYZ"[axis]


def _axis_vector(axis: str) -> np.ndarray:
    return np.eye(3)["XYZ".index(axis[1])] * (1.0 if axis[0] == "+" else -1.0)
