"""Trained models on disk: a directory with the weights (``model.safetensors``) and a JSON model card.

The weights are a safetensors file, read with its NumPy API: no pickle, nothing in a model file is ever
executed, and playing needs no torch. A directory written before (``model.pt``, a torch ``state_dict``)
still loads where PyTorch is installed, and ``puppeteer convert-model DIR`` rewrites it. The card says
which skeleton the model is for, its config, how it was trained and how well it does; a card or weights
file that does not fit is refused with the file and the field at fault.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import zipfile
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np
from safetensors import SafetensorError
from safetensors.numpy import load_file, save

from ..errors import ModelFileError, SkeletonError, require_torch
from ..fk import forward_kinematics
from ..motion.motion import Motion
from ..motion.skeleton import Skeleton
from .codec import ModelConfig, WindowCodec, weight_shapes

WEIGHTS_NAME = "model.safetensors"
OLD_WEIGHTS_NAME = "model.pt"  # a torch state_dict: the format before safetensors
CARD_NAME = "card.json"
CHECKPOINT_NAME = "checkpoint.pt"
FORMAT = "puppeteering-workbench model 1"
#: the shipped default model: inside the package when installed from a wheel, else the repository's models/
_PACKAGED_MODEL = Path(__file__).resolve().parents[2] / "models" / "default"
DEFAULT_MODEL = _PACKAGED_MODEL if _PACKAGED_MODEL.is_dir() else Path(__file__).resolve().parents[3] / "models" / "default"


class Model:
    """A trained autoencoder: its weights, its skeleton and its card; NumPy in, NumPy out, no torch.

    ``weights`` are NumPy arrays by the names of `workbench.core.model.weight_shapes`; `codec` plays them.

    Examples
    --------
    >>> import workbench as wb
    >>> model = wb.load_model()
    >>> z = model.encode(wb.load_motion("deepmimic:dance_a").rotations[None, :8])
    >>> z.shape
    (1, 32)
    """

    def __init__(self, config: ModelConfig, weights: dict, skeleton: Skeleton, card: dict | None = None, path=None):
        self.config, self.weights, self.skeleton, self.card, self.path = config, dict(weights), skeleton, card or {}, path
        self.codec = WindowCodec(config, self.weights)

    def _batched(self, fn, x, batch_size: int) -> np.ndarray:
        """Run ``fn`` over ``x`` in batches; NumPy float64 out."""
        x = np.asarray(x)
        return np.concatenate([fn(x[k : k + batch_size]) for k in range(0, max(len(x), 1), batch_size)]).astype(np.float64)

    def encode(self, windows, batch_size: int = 1024) -> np.ndarray:
        """Latents ``(N, D)`` of pose windows ``(N, L, J, 4)``."""
        return self._batched(self.codec.encode_batch, windows, batch_size)

    def decode(self, z, batch_size: int = 1024) -> np.ndarray:
        """Unit quaternions ``(N, L, J, 4)`` from latents ``(N, D)``."""
        return self._batched(self.codec.decode_batch, z, batch_size)

    def positions(self, rotations) -> np.ndarray:
        """FK of rotations ``(..., J, 4)`` on the model's skeleton: ``(..., P, 3)`` cm relative to the root."""
        return forward_kinematics(np.asarray(rotations, dtype=np.float64), self.skeleton.offsets, self.skeleton.parents)

    @property
    def align(self) -> float | None:
        """The share by which the engine aligns this model's controlled sequences with its stream (`Engine`'s
        ``align``), as its card's ``engine`` section gives it: `puppeteer train` measures whether the model
        trembles under its controls (`perform.alignment_for`); None (a card without it too): not aligned."""
        return self.card.get("engine", {}).get("align")

    def network(self):
        """The torch network with these weights (needs PyTorch: training on, or comparing with torch)."""
        require_torch("the model's torch network")
        from .network import network_from_weights

        return network_from_weights(self.config, self.weights)

    def __repr__(self):
        return f"Model({str(self.path or '(not saved)')!r}, {self.skeleton.n_joints} joints, latent {self.config.latent_dim})"


def check_motion_fits(skeleton: Skeleton, motion: Motion) -> None:
    """Raise `SkeletonError` unless ``motion`` has the joints (names and tree) of ``skeleton``."""
    theirs = motion.skeleton
    if theirs.joint_names != skeleton.joint_names or theirs.parents[: theirs.n_joints] != skeleton.parents[: skeleton.n_joints]:
        missing = [n for n in skeleton.joint_names if n not in theirs.joint_names]
        extra = [n for n in theirs.joint_names if n not in skeleton.joint_names]
        raise SkeletonError(
            f"{motion.source}: its skeleton does not match the model's ({skeleton.n_joints} joints: "
            f"{', '.join(skeleton.joint_names)}); the motion has {theirs.n_joints} joints"
            + (f", lacks {', '.join(missing)}" if missing else "")
            + (f", has others: {', '.join(extra)}" if extra else "")
            + ("" if missing or extra else ", in another order or tree")
        )


def skeleton_to_dict(skeleton: Skeleton) -> dict:
    return {
        "names": list(skeleton.names),
        "parents": list(skeleton.parents),
        "offsets_cm": np.round(skeleton.offsets, 6).tolist(),
        "n_joints": skeleton.n_joints,
        "rotation_orders": list(skeleton.rotation_orders) if skeleton.rotation_orders else None,
        "aliases": dict(skeleton.aliases),
    }


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_model(model: Model, out_dir, card: dict | None = None) -> Path:
    """Write ``out_dir/model.safetensors`` and ``out_dir/card.json``; returns the directory."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    weights = out / WEIGHTS_NAME
    weights.write_bytes(save({name: np.ascontiguousarray(value) for name, value in model.weights.items()}))
    card = {**model.card, **(card or {})}
    card.update(
        format=FORMAT,
        skeleton=skeleton_to_dict(model.skeleton),
        model_config=asdict(model.config),
        weights={"file": WEIGHTS_NAME, "sha256": _sha256(weights)},
    )
    (out / CARD_NAME).write_text(json.dumps(card, indent=1) + "\n")
    model.card, model.path = card, out
    return out


def convert_model(folder) -> Path:
    """Rewrite a model directory of before safetensors (``model.pt``) as ``model.safetensors``; needs PyTorch."""
    model = load_model(folder)
    save_model(model, folder)
    old = Path(folder) / OLD_WEIGHTS_NAME
    if old.is_file():
        old.unlink()
    return Path(folder)


def _field(card, name, kind, card_path):
    if name not in card:
        raise ModelFileError(card_path, f"the card lacks the field {name!r}")
    if not isinstance(card[name], kind):
        raise ModelFileError(card_path, f"card field {name!r} must be {kind.__name__ if isinstance(kind, type) else 'valid'}")
    return card[name]


def model_fingerprint(model: Model) -> str:
    """The SHA-256 of the model's weights: changes whenever any weight changes (the index's cache key, the
    session file's name for its model)."""
    h = hashlib.sha256()
    for name, array in model.weights.items():
        h.update(name.encode())
        h.update(np.ascontiguousarray(array).tobytes())
    return h.hexdigest()


def load_model(path=None) -> Model:
    """Load a model directory written by `save_model` (``puppeteer train``); no argument: the shipped default."""
    folder = Path(path) if path is not None else DEFAULT_MODEL
    card_path = folder / CARD_NAME
    if not folder.is_dir():
        hint = (
            ""
            if path is not None
            else " (the shipped default: models/default in the repository, workbench/models/default in a wheel)"
        )
        raise ModelFileError(folder, "no such model directory" + hint)
    try:
        card = json.loads(card_path.read_text())
    except FileNotFoundError:
        raise ModelFileError(card_path, "no model card here") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(card_path, f"the model card is not readable JSON: {exc}") from None
    if not isinstance(card, dict):
        raise ModelFileError(card_path, "the model card must be a JSON object")
    if card.get("format") != FORMAT:
        raise ModelFileError(card_path, f"card field 'format' must be {FORMAT!r}, found {card.get('format')!r}")

    raw_config = _field(card, "model_config", dict, card_path)
    known = {f.name for f in fields(ModelConfig)}
    unknown = sorted(set(raw_config) - known)
    if unknown:
        raise ModelFileError(card_path, f"card field 'model_config' has unknown keys: {', '.join(unknown)}")
    try:
        config = ModelConfig(**raw_config)
    except (TypeError, ValueError) as exc:
        raise ModelFileError(card_path, f"card field 'model_config': {exc}") from None

    raw_skel = _field(card, "skeleton", dict, card_path)
    try:
        skeleton = Skeleton(
            names=tuple(raw_skel["names"]),
            parents=tuple(int(p) for p in raw_skel["parents"]),
            offsets=np.array(raw_skel["offsets_cm"], dtype=np.float64),
            n_joints=int(raw_skel["n_joints"]),
            rotation_orders=tuple(raw_skel["rotation_orders"]) if raw_skel.get("rotation_orders") else None,
            aliases=dict(raw_skel.get("aliases") or {}),
        )
    except SkeletonError as exc:  # a KeyError too, but the tree is at fault, not a missing key
        raise ModelFileError(card_path, f"card field 'skeleton': {exc}") from None
    except KeyError as exc:
        raise ModelFileError(card_path, f"card field 'skeleton' lacks {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ModelFileError(card_path, f"card field 'skeleton': {exc}") from None
    if skeleton.n_joints != config.n_joints:
        raise ModelFileError(
            card_path, f"card field 'skeleton' has {skeleton.n_joints} joints, 'model_config' says {config.n_joints}"
        )

    engine = card.get("engine", {})
    if not isinstance(engine, dict) or not (
        engine.get("align") is None or type(engine["align"]) in (int, float) and 0 <= engine["align"] < 1
    ):
        raise ModelFileError(card_path, f"card field 'engine.align' must be a number in [0, 1) or null, found {engine!r}")
    weights_field = card.get("weights") if isinstance(card.get("weights"), dict) else {}
    weights_path = folder / str(weights_field.get("file") or OLD_WEIGHTS_NAME)
    if weights_path.name not in (WEIGHTS_NAME, OLD_WEIGHTS_NAME):
        raise ModelFileError(card_path, f"card field 'weights.file' must be {WEIGHTS_NAME!r}, found {weights_path.name!r}")
    if not weights_path.is_file():
        raise ModelFileError(weights_path, "no weights file here")
    expected_hash = weights_field.get("sha256")
    if expected_hash and expected_hash != _sha256(weights_path):
        raise ModelFileError(weights_path, "the weights do not match the card (sha256 differs): damaged, or from another model")
    weights = _read_weights(weights_path)
    expected = weight_shapes(config)
    missing = [k for k in expected if k not in weights]
    extra = [k for k in weights if k not in expected]
    if missing or extra:
        raise ModelFileError(weights_path, f"weights do not fit the card's model: missing {missing[:3]}, unexpected {extra[:3]}")
    for key, shape in expected.items():
        if weights[key].shape != shape:
            raise ModelFileError(weights_path, f"weight {key!r} has shape {weights[key].shape}, the card's model needs {shape}")
    return Model(config, {k: weights[k] for k in expected}, skeleton, card, folder)


def _read_weights(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a weights file by name: safetensors, or (with PyTorch) an old ``model.pt``."""
    if path.name == WEIGHTS_NAME:
        try:
            return load_file(str(path))
        except (SafetensorError, OSError, ValueError) as exc:
            raise ModelFileError(path, f"not a readable safetensors file (damaged?): {str(exc).splitlines()[0][:200]}") from None
    try:
        torch = require_torch("reading weights in the format before safetensors")
    except ImportError as exc:
        raise ModelFileError(path, f"{exc}; or convert it once where PyTorch is: puppeteer convert-model {path.parent}") from None
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, zipfile.BadZipFile, ValueError, OSError) as exc:
        raise ModelFileError(
            path, f"not a readable weights file (damaged, or not a state_dict): {str(exc).splitlines()[0][:200]}"
        ) from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ModelFileError(path, "not a state_dict of tensors")
    return {name: tensor.numpy() for name, tensor in state.items()}
