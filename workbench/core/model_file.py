"""Trained models on disk: a directory with the weights (a ``state_dict``) and a JSON model card.

Weights are read with ``torch.load(..., weights_only=True)``: nothing in a model file is ever executed.
The card says which skeleton the model is for, its config, how it was trained and how well it does;
a card or weights file that does not fit is refused with the file and the field at fault.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import zipfile
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np
import torch

from .errors import ModelFileError, SkeletonError
from .fk import forward_kinematics
from .model import AdversarialAutoencoder, ModelConfig
from .motion import Motion
from .skeleton import Skeleton

WEIGHTS_NAME = "model.pt"
CARD_NAME = "card.json"
CHECKPOINT_NAME = "checkpoint.pt"
FORMAT = "puppeteering-workbench model 1"
#: the shipped default model: inside the package when installed from a wheel, else the repository's models/
_PACKAGED_MODEL = Path(__file__).resolve().parents[1] / "models" / "default"
DEFAULT_MODEL = _PACKAGED_MODEL if _PACKAGED_MODEL.is_dir() else Path(__file__).resolve().parents[2] / "models" / "default"


class Model:
    """A trained autoencoder with its skeleton and card; NumPy in, NumPy out.

    Examples
    --------
    >>> import workbench as wb
    >>> model = wb.load_model()
    >>> z = model.encode(wb.load_motion("deepmimic:dance_a").rotations[None, :8])
    >>> z.shape
    (1, 32)
    """

    def __init__(self, net: AdversarialAutoencoder, skeleton: Skeleton, card: dict | None = None, path=None):
        self.net, self.skeleton, self.card, self.path = net.eval(), skeleton, card or {}, path

    @property
    def config(self) -> ModelConfig:
        return self.net.config

    @torch.no_grad()
    def _batched(self, fn, x, batch_size: int) -> np.ndarray:
        """Run ``fn`` over ``x`` in batches on the device the network is on; NumPy float64 out."""
        device = next(self.net.parameters()).device
        x = torch.as_tensor(np.asarray(x), dtype=torch.float32)
        parts = [fn(x[k : k + batch_size].to(device)).cpu() for k in range(0, max(len(x), 1), batch_size)]
        return torch.cat(parts).double().numpy()

    def encode(self, windows, batch_size: int = 1024) -> np.ndarray:
        """Latents ``(N, D)`` of pose windows ``(N, L, J, 4)``."""
        return self._batched(self.net.encode, windows, batch_size)

    def decode(self, z, batch_size: int = 1024) -> np.ndarray:
        """Unit quaternions ``(N, L, J, 4)`` from latents ``(N, D)``."""
        return self._batched(self.net.decode, z, batch_size)

    def positions(self, rotations) -> np.ndarray:
        """FK of rotations ``(..., J, 4)`` on the model's skeleton: ``(..., P, 3)`` cm relative to the root."""
        return forward_kinematics(np.asarray(rotations, dtype=np.float64), self.skeleton.offsets, self.skeleton.parents)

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
    """Write ``out_dir/model.pt`` (state_dict) and ``out_dir/card.json``; returns the directory."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    weights = out / WEIGHTS_NAME
    torch.save(model.net.state_dict(), weights)
    card = {**model.card, **(card or {})}
    card.update(format=FORMAT, skeleton=skeleton_to_dict(model.skeleton), model_config=asdict(model.config),
                weights={"file": WEIGHTS_NAME, "sha256": _sha256(weights)})
    (out / CARD_NAME).write_text(json.dumps(card, indent=1) + "\n")
    model.card, model.path = card, out
    return out


def _field(card, name, kind, card_path):
    if name not in card:
        raise ModelFileError(card_path, f"the card lacks the field {name!r}")
    if not isinstance(card[name], kind):
        raise ModelFileError(card_path, f"card field {name!r} must be {kind.__name__ if isinstance(kind, type) else 'valid'}")
    return card[name]


def load_model(path=None) -> Model:
    """Load a model directory written by `save_model` (``puppeteer train``); no argument: the shipped default."""
    folder = Path(path) if path is not None else DEFAULT_MODEL
    card_path, weights_path = folder / CARD_NAME, folder / WEIGHTS_NAME
    if not folder.is_dir():
        hint = "" if path is not None else " (the shipped default: models/default in the repository, workbench/models/default in a wheel)"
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
            names=tuple(raw_skel["names"]), parents=tuple(int(p) for p in raw_skel["parents"]),
            offsets=np.array(raw_skel["offsets_cm"], dtype=np.float64), n_joints=int(raw_skel["n_joints"]),
            rotation_orders=tuple(raw_skel["rotation_orders"]) if raw_skel.get("rotation_orders") else None,
            aliases=dict(raw_skel.get("aliases") or {}),
        )
    except KeyError as exc:
        raise ModelFileError(card_path, f"card field 'skeleton' lacks {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ModelFileError(card_path, f"card field 'skeleton': {exc}") from None
    if skeleton.n_joints != config.n_joints:
        raise ModelFileError(card_path, f"card field 'skeleton' has {skeleton.n_joints} joints, 'model_config' says {config.n_joints}")

    if not weights_path.is_file():
        raise ModelFileError(weights_path, "no weights file here")
    expected_hash = (card.get("weights") or {}).get("sha256")
    if expected_hash and expected_hash != _sha256(weights_path):
        raise ModelFileError(weights_path, "the weights do not match the card (sha256 differs): damaged, or from another model")
    try:
        state = torch.load(weights_path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, zipfile.BadZipFile, ValueError, OSError) as exc:
        raise ModelFileError(weights_path, f"not a readable weights file (damaged, or not a state_dict): {str(exc).splitlines()[0][:200]}") from None
    net = AdversarialAutoencoder(config)
    expected = net.state_dict()
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ModelFileError(weights_path, "not a state_dict of tensors")
    missing = [k for k in expected if k not in state]
    extra = [k for k in state if k not in expected]
    if missing or extra:
        raise ModelFileError(weights_path, f"weights do not fit the card's model: missing {missing[:3]}, unexpected {extra[:3]}")
    for key, tensor in expected.items():
        if state[key].shape != tensor.shape:
            raise ModelFileError(weights_path, f"weight {key!r} has shape {tuple(state[key].shape)}, the card's model needs {tuple(tensor.shape)}")
    net.load_state_dict(state)
    return Model(net, skeleton, card, folder)
