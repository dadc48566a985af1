"""OSC in and out (what comes in needs the extra ``[osc]``: python-osc): the workbench among Max/MSP, Pure
Data, TouchDesigner, Unity and Blender.

**Out** (default 127.0.0.1:9004), every frame the engine emits (50 fps), in the address scheme of the
public "AI-Toolbox" tools so that their Max patches receive our dancer:
``/mocap/0/joint/pos_world`` all points' x y z (cm, relative to the root, world axes: +Y up, +X the
dancer's forward, +Z its right) and ``/mocap/0/joint/rot_world`` all points' w x y z (world rotations,
unit quaternions; a site has its parent's). Also ``/workbench/frame`` (the stream's frame index),
``/workbench/instrument/strike`` (filter, strength) for each excitation, and ``/workbench/controls``
(the engine's controls as JSON) whenever they change.

**In** (default 127.0.0.1:9002, loopback unless asked otherwise): every control, as `ADDRESSES` lists
(``docs/osc.md``, written by ``python -m workbench.devices.osc > docs/osc.md``). A
malformed packet, a wrong argument type, a value the engine refuses or an unknown address is logged
and counted, and never stops the server.
"""

from __future__ import annotations

import itertools
import json
import logging
import socket
import struct
from dataclasses import dataclass

import numpy as np

from ..core.engine.background import Background
from ..core.errors import OscError, WorkbenchError
from ..core.fk import forward_kinematics_with_rotations
from ..core.instrument import PARAMETERS
from ..core.motion import load_motion

__all__ = ["ADDRESSES", "OscBridge", "OscError", "OscSender", "address_table", "document", "world_rotations"]

log = logging.getLogger("workbench.osc")
DEFAULT_SEND = ("127.0.0.1", 9004)
DEFAULT_LISTEN = ("127.0.0.1", 9002)
LOOPBACK = ("127.0.0.1", "localhost", "::1")


def _osc():
    """python-osc's packet parser, for what comes in."""
    try:
        from pythonosc import osc_packet
    except ImportError:
        raise OscError("OSC needs the [osc] extra: pip install 'puppeteering-workbench[osc]'") from None
    return osc_packet


@dataclass(frozen=True)
class Address:
    """An inbound address: ``args`` the OSC types it takes (s string, i int, f float; ``*`` any number of
    the type before it), what it does, and how (``apply(bridge, *args)``)."""

    path: str
    args: str
    doc: str
    apply: object


def _orientation_joint(bridge):
    o = bridge.engine.controls.orientation
    return o.name if o is not None else bridge.orientation_joint


ADDRESSES = [
    Address(
        "/workbench/playhead/clip",
        "s",
        "play this recording: a bundled name (deepmimic:dance_b) or a file",
        lambda b, source: b.engine.set_motion(load_motion(source)),
    ),
    Address(
        "/workbench/playhead/range",
        "ii",
        "read frames [start, stop) of the recording",
        lambda b, start, stop: b.engine.set_playhead(start=start, stop=stop),
    ),
    Address(
        "/workbench/playhead/increment",
        "i",
        "frames the playhead moves per step (0 holds it)",
        lambda b, n: b.engine.set_playhead(increment=n),
    ),
    Address(
        "/workbench/playhead/loop",
        "i",
        "1 loops the frame range, 0 stops at its end",
        lambda b, on: b.engine.set_playhead(loop=bool(on)),
    ),
    Address(
        "/workbench/orientation",
        "sfff",
        "hold a joint at Euler angles (degrees, intrinsic XYZ)",
        lambda b, joint, x, y, z: b.engine.set_orientation(joint, euler=(x, y, z)),
    ),
    Address(
        "/workbench/orientation/euler",
        "fff",
        "new Euler angles for the held joint (degrees, XYZ)",
        lambda b, x, y, z: b.engine.set_orientation(_orientation_joint(b), euler=(x, y, z)),
    ),
    Address(
        "/workbench/orientation/iterations",
        "ii",
        "enc and int: autoencoding passes, and how many set the joint again",
        lambda b, enc, overwrite: b.engine.set_iterations(enc, overwrite),
    ),
    Address("/workbench/orientation/off", "", "let the held joint go", lambda b: b.engine.clear_orientation()),
    Address(
        "/workbench/reach",
        "sfffif",
        "pull a joint toward x y z (cm from the root) with png neighbours and scale sca",
        lambda b, joint, x, y, z, png, sca: b.engine.set_reach(joint, (x, y, z), png=png, sca=sca),
    ),
    Address(
        "/workbench/reach/target",
        "sfff",
        "a new target for a joint (its png, sca and method kept; new: the grip, png 1, sca 1)",
        lambda b, joint, x, y, z: b.engine.set_reach(joint, (x, y, z)),
    ),
    Address(
        "/workbench/reach/method",
        "ss",
        "how a reaching joint gets there: grip (it takes hold: the default) or paper (the paper's method)",
        lambda b, joint, method: b.engine.set_reach(joint, method=method),
    ),
    Address("/workbench/reach/off", "s", "let one joint go", lambda b, joint: b.engine.clear_reach(joint)),
    Address("/workbench/reach/all_off", "", "let every reaching joint go", lambda b: b.engine.clear_reach()),
    Address(
        "/workbench/latent/offset",
        "f*",
        "add this vector to every encoding (as many floats as latent dimensions; none: off)",
        lambda b, *v: b.engine.set_latent_offset(list(v) if v else None),
    ),
    Address(
        "/workbench/latent/walk", "f", "latent random walk step size (0: off)", lambda b, step: b.engine.set_random_walk(step)
    ),
    *[
        Address(
            f"/workbench/instrument/{p.name}",
            "f",
            f"instrument {p.name}, {p.low:g} to {p.high:g}",
            lambda b, v, name=p.name: b.require_instrument().set_parameter(name, v),
        )
        for p in PARAMETERS.values()
    ],
    Address(
        "/workbench/instrument/kind",
        "s",
        "excitation: impulse, chain or noise",
        lambda b, kind: b.require_instrument().set_kind(kind),
    ),
    Address(
        "/workbench/instrument/joints",
        "s*",
        "the joints that excite the filters, by name",
        lambda b, *names: b.require_instrument().set_joints(names),
    ),
    Address(
        "/workbench/sensor/drive",
        "i",
        "1: the live sensor drives its joint's target; 0: it does not",
        lambda b, on: b.set_sensor_drive(bool(on)),
    ),
    Address(
        "/workbench/camera/landmarks",
        "f*",
        "one person's 17 COCO keypoints (nose first), each x y (pixels, y down) and confidence: a tracker "
        "outside the page steers the camera's joint (`CameraPuppeteer`)",
        lambda b, *values: b.require_camera().on_landmarks(np.array(values)),
    ),
    Address(
        "/workbench/camera/neutral",
        "",
        "take the tracked person's pose now as the dancer's usual one",
        lambda b: b.require_camera().set_neutral(),
    ),
    Address("/workbench/camera/off", "", "let the camera's joint go", lambda b: b.require_camera().stop()),
]
_BY_PATH = {a.path: a for a in ADDRESSES}


def address_table() -> str:
    """The inbound addresses as a Markdown table (docs/osc.md is this, written by ``python -m workbench.devices.osc``)."""
    rows = ["| address | arguments | what it does |", "|---|---|---|"]
    rows += [
        f"| `{a.path}` | {' '.join(a.args.rstrip('*')) + (' …' if a.args.endswith('*') else '') or '—'} | {a.doc} |"
        for a in ADDRESSES
    ]
    return "\n".join(rows)


def _convert(types: str, args: tuple) -> tuple:
    """Check and convert arguments against ``types``; ints pass for floats, nothing else is coerced."""
    if types.endswith("*"):
        kind = types[0]
        types = kind * len(args)
    if len(args) != len(types):
        raise OscError(f"expected {len(types)} arguments ({types or 'none'}), got {len(args)}")
    out = []
    for kind, value in zip(types, args):
        if kind == "s" and isinstance(value, str):
            out.append(value)
        elif kind == "i" and isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            out.append(int(value))
        elif kind == "f" and isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
            out.append(float(value))
        else:
            raise OscError(f"argument {value!r} is not of type {kind}")
    return tuple(out)


def _osc_string(text: str) -> bytes:
    """An OSC string: its bytes, then NULs (at least one) to a multiple of four."""
    raw = text.encode("utf-8") + b"\0"
    return raw + b"\0" * (-len(raw) % 4)


def _message(address: str, values) -> bytes:
    """One OSC 1.0 message, encoded here rather than by python-osc's builder, which parses every message it
    builds again: a frame's three messages took the live clock's thread 0.3 ms that way, 40 times as long
    (benchmarks/osc_rate.py). Strings go as s, ints as i, everything else as f; an array of floats in one piece."""
    if isinstance(values, np.ndarray) and values.dtype.kind == "f":
        return _osc_string(address) + _osc_string("," + "f" * values.size) + values.astype(">f4").tobytes()
    tags, data = ",", []
    for v in values:
        if isinstance(v, str):
            tags += "s"
            data.append(_osc_string(v))
        elif isinstance(v, (int, np.integer)):
            tags += "i"
            data.append(struct.pack(">i", int(v)))
        else:
            tags += "f"
            data.append(struct.pack(">f", float(v)))
    return _osc_string(address) + _osc_string(tags) + b"".join(data)


def world_rotations(rotations: np.ndarray, skeleton) -> np.ndarray:
    """World rotations ``(..., P, 4)`` of every point of poses ``(..., J, 4)`` (sites take their parent's)."""
    _, world = forward_kinematics_with_rotations(rotations[None], skeleton.offsets, skeleton.parents)
    world = np.asarray(world)[0]
    if world.shape[-2] < len(skeleton.parents):  # the sites ride on their parents
        world = np.concatenate([world, world[..., list(skeleton.parents[world.shape[-2] :]), :]], axis=-2)
    return world


class OscSender:
    """Sends OSC messages to ``HOST, PORT``; counts what went out and what could not."""

    def __init__(self, send=DEFAULT_SEND):
        self.send_to = tuple(send)
        self.sent = self.send_errors = 0
        self.last_problem = ""
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(self, address: str, values) -> None:
        try:
            self._socket.sendto(_message(address, values), self.send_to)
            self.sent += 1
        except OSError as exc:  # nobody listening (ICMP refused) or the network went away: count, carry on
            self.send_errors += 1
            self.last_problem = f"send {address}: {exc}"

    def send_frame(self, index: int, rotations: np.ndarray, positions: np.ndarray, skeleton, world=None) -> None:
        """One frame in the AI-Toolbox scheme, then its index; ``world``: its world rotations, if known."""
        world = world_rotations(rotations, skeleton) if world is None else world
        self.send("/mocap/0/joint/pos_world", np.asarray(positions, np.float32).reshape(-1))
        self.send("/mocap/0/joint/rot_world", np.asarray(world, np.float32).reshape(-1))
        self.send("/workbench/frame", [int(index)])

    def close(self) -> None:
        self._socket.close()


class OscBridge(Background):
    """Sends the engine's frames (and the instrument's strikes, and control changes) and applies controls
    it receives on its thread. ``sensor_driver``: a `SensorDriver` that ``/workbench/sensor/drive`` switches;
    ``camera``: a `CameraPuppeteer` that ``/workbench/camera/...`` feeds."""

    thread_name = "workbench-osc-in"

    def __init__(
        self,
        engine,
        instrument=None,
        sensor_driver=None,
        send=DEFAULT_SEND,
        listen=DEFAULT_LISTEN,
        orientation_joint: str = "right_shoulder",
        camera=None,
    ):
        _osc()
        self.engine, self.instrument, self.sensor_driver, self.camera = engine, instrument, sensor_driver, camera
        self.send_to, self.listen_on, self.orientation_joint = send, listen, orientation_joint
        self.sender: OscSender | None = None
        self.received = self.applied = self.malformed = self.unknown = self.rejected = 0
        self.last_problem = ""
        self._strikes_seen = 0
        self._steps: tuple = ()  # the last two steps' (first index, rotations, world rotations, skeleton)
        self._in = None
        super().__init__()

    # ---- life cycle ----
    def _starting(self) -> None:  # on the caller's thread: a port in use is said at once
        if self.listen_on is not None and self._in is None:
            host = self.listen_on[0]
            if host not in LOOPBACK:
                log.warning("OSC listening on %s: anyone on that network can steer the workbench", host)
            self._in = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                self._in.bind(tuple(self.listen_on))
            except OSError as exc:
                self._in.close()
                self._in = None
                raise OscError(f"cannot listen for OSC on {self.listen_on[0]}:{self.listen_on[1]} ({exc})") from None
            self._in.settimeout(0.1)
            self.listen_on = self._in.getsockname()
        if self.send_to is not None:
            self.sender = OscSender(self.send_to)
            self.engine.add_step_listener(self.on_step)
            self.engine.add_listener(self.on_frame)
            self.engine.watch(self.on_controls)

    def stop(self) -> None:
        self.engine.remove_listener(self.on_frame)
        self.engine.remove_step_listener(self.on_step)
        self.engine.unwatch(self.on_controls)
        super().stop()

    def _stopped(self) -> None:  # the sender is kept, closed: what it sent is still counted
        if self._in is not None:
            self._in.close()
        if self.sender is not None:
            self.sender.close()
        self._in = None

    # ---- out ----
    def on_step(self, frames, motion) -> None:
        """Engine step listener, on the stepping thread: the world rotations of a step's frames at once. One
        frame at a time they took the live clock's thread a third of a millisecond each (benchmarks/osc_rate.py)."""
        self._steps = self._steps[-1:] + (
            (frames.first, frames.rotations, world_rotations(frames.rotations, motion.skeleton), motion.skeleton),
        )

    def _world(self, index, rotations, skeleton):
        """The frame's world rotations: from its step where one gave this very pose, else worked out now (a held
        frame after a failed step, a frame handed in from elsewhere)."""
        for first, local, world, of in self._steps:
            k = index - first
            if 0 <= k < len(local) and of is skeleton and np.array_equal(local[k], rotations):
                return world[k]
        return world_rotations(rotations, skeleton)

    def on_frame(self, index, rotations, positions) -> None:
        """Engine listener: one frame out."""
        skeleton = self.engine.motion.skeleton
        self.sender.send_frame(index, rotations, positions, skeleton, self._world(index, rotations, skeleton))
        if self.instrument is not None:
            exciter = self.instrument.exciter
            new = min(exciter.strikes - self._strikes_seen, len(exciter.events))
            for event in reversed(list(itertools.islice(reversed(exciter.events), new))):  # the newest, not all 10,000
                self.sender.send("/workbench/instrument/strike", [event.filter, event.strength])
            self._strikes_seen = exciter.strikes

    def on_controls(self, controls) -> None:
        """Engine watcher: the controls as JSON, whenever they change."""
        self.sender.send("/workbench/controls", [json.dumps(controls.to_dict())])

    # ---- in ----
    @property
    def sent(self) -> int:
        return self.sender.sent if self.sender is not None else 0

    def require_instrument(self):
        if self.instrument is None:
            raise OscError("no instrument is attached to this OSC bridge")
        return self.instrument

    def require_camera(self):
        if self.camera is None:
            raise OscError("no camera puppeteer is attached to this OSC bridge")
        return self.camera

    def set_sensor_drive(self, on: bool) -> None:
        if self.sensor_driver is None:
            raise OscError("no live sensor is attached to this OSC bridge")
        if on and not self.sensor_driver.active:
            self.sensor_driver.start()
        elif not on and self.sensor_driver.active:
            self.sensor_driver.stop()

    def handle(self, address: str, args: tuple) -> bool:
        """Apply one message; False (logged and counted) if it could not be."""
        target = _BY_PATH.get(address)
        if target is None:
            self.unknown += 1
            self._problem(f"unknown OSC address {address!r}")
            return False
        try:
            target.apply(self, *_convert(target.args, tuple(args)))
        except (WorkbenchError, ValueError, TypeError) as exc:
            self.rejected += 1
            self._problem(f"{address}: {exc}")
            return False
        self.applied += 1
        return True

    def handle_packet(self, data: bytes) -> None:
        """Parse one datagram (a message or a bundle) and apply what it holds."""
        osc_packet = _osc()
        try:  # the arguments are decoded lazily: read them here, where bad bytes are caught
            messages = [(m.message.address, tuple(m.message.params)) for m in osc_packet.OscPacket(data).messages]
        except Exception as exc:  # ParseError, UnicodeDecodeError, and whatever else odd bytes make the parser raise
            self.malformed += 1
            self._problem(f"malformed OSC packet of {len(data)} bytes ({type(exc).__name__}: {exc})")
            return
        for address, args in messages:
            self.handle(address, args)

    def _problem(self, text: str) -> None:
        self.last_problem = text
        log.warning(text)

    def _run(self) -> None:  # the receiving thread: with nothing to listen on, it ends at once
        while self._in is not None and not self._stop.is_set():
            try:
                data, _ = self._in.recvfrom(65536)
            except socket.timeout:
                continue
            except OSError:
                break
            self.received += 1
            try:
                self.handle_packet(data)
            except Exception as exc:  # never let one packet end the server
                self.rejected += 1
                self._problem(f"OSC packet failed: {exc}")


def document() -> str:
    """docs/osc.md: this module's description and the address table (``python -m workbench.devices.osc``)."""
    return f"# OSC\n\n{__doc__.strip()}\n\n## Addresses in\n\n{address_table()}\n"


if __name__ == "__main__":
    print(document(), end="")
