"""The adversarial autoencoder of pose sequences (docs/design.md §1), its configuration, its losses, and
`WindowCodec`, its trained encode and decode for one window at a time without torch (the engine's path).

Encoder: LSTM layers over the sequence → dense → latent (linear: the latent may be negative). Decoder:
dense → repeated over the sequence → LSTM layers → per-frame pose. Discriminator: an MLP on latent
vectors that tells samples of the prior N(0, I) from encodings; its verdict, with gradients, is the
encoder's adversarial loss, so the prior really shapes the latent space. No I/O here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .fk import forward_kinematics


@dataclass
class ModelConfig:
    """Hyperparameters; the defaults are the documented ones. Saved in the model card.

    The sizes were chosen by measurement (benchmarks/model_speed.py): one encode+decode of one window
    must stay well under a millisecond on one CPU thread, so that ten iterations of joint orientation
    control fit a 50 fps engine step with headroom.
    """

    n_joints: int = 13
    seq_len: int = 8  # frames of a window, at 50 fps
    latent_dim: int = 32  # dimensions of the latent vector a window is encoded to
    hidden: int = 96  # LSTM units per layer
    lstm_layers: int = 1  # LSTM layers in the encoder and in the decoder
    dense: int = 96  # units of the dense layers between the LSTMs and the latent vector
    disc_hidden: int = 128  # units of the discriminator's hidden layers
    # loss weights
    w_rotation: float = 4.0  # weight of the rotation loss
    w_position: float = 0.5  # weight of the forward-kinematics position loss
    w_norm: float = 0.1  # weight of the loss that keeps decoded quaternions of unit length
    w_prior: float = 0.3  # weight of the adversarial loss that pulls the latents toward the Gaussian prior
    position_scale_cm: float = 10.0  # the position loss is the mean squared error in units of this
    joint_weights: tuple[float, ...] | None = None  # per joint, for the rotation loss; None: all 1

    def __post_init__(self):
        for name in ("n_joints", "seq_len", "latent_dim", "hidden", "lstm_layers", "dense", "disc_hidden"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"ModelConfig.{name} must be a positive whole number, got {value!r}")
        if self.joint_weights is not None:
            self.joint_weights = tuple(float(w) for w in self.joint_weights)
            if len(self.joint_weights) != self.n_joints:
                raise ValueError(f"ModelConfig.joint_weights needs {self.n_joints} values, got {len(self.joint_weights)}")


def canonical_signs(x: torch.Tensor) -> torch.Tensor:
    """Choose the sign of each joint's quaternions per window: w ≥ 0 on the first frame, continuous after.

    q and −q are one rotation; fixing the sign this way gives the encoder one input per pose sequence.
    ``x (B, L, J, 4)``.
    """
    dots = (x[:, 1:] * x[:, :-1]).sum(-1, keepdim=True)
    steps = torch.where(dots < 0, -1.0, 1.0).to(x.dtype)
    first = torch.where(x[:, :1, :, :1] < 0, -1.0, 1.0).to(x.dtype)
    return x * torch.cumprod(torch.cat((first, steps), dim=1), dim=1)


class AdversarialAutoencoder(nn.Module):
    """Pose sequences ``(B, L, J, 4)`` ↔ latent vectors ``(B, D)``, and the prior's discriminator."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        c = self.config = config
        pose = c.n_joints * 4
        self.encoder_lstm = nn.LSTM(pose, c.hidden, c.lstm_layers, batch_first=True)
        self.encoder_dense = nn.Sequential(nn.Linear(c.hidden, c.dense), nn.ReLU(), nn.Linear(c.dense, c.latent_dim))
        self.decoder_dense = nn.Sequential(nn.Linear(c.latent_dim, c.dense), nn.ReLU())
        self.decoder_lstm = nn.LSTM(c.dense, c.hidden, c.lstm_layers, batch_first=True)
        self.decoder_out = nn.Linear(c.hidden, pose)
        self.discriminator = nn.Sequential(
            nn.Linear(c.latent_dim, c.disc_hidden), nn.ELU(),
            nn.Linear(c.disc_hidden, c.disc_hidden), nn.ELU(),
            nn.Linear(c.disc_hidden, 1),
        )  # fmt: skip

    def _check(self, x):
        c = self.config
        if x.dim() != 4 or tuple(x.shape[1:]) != (c.seq_len, c.n_joints, 4):
            raise ValueError(f"pose sequences must be (B, {c.seq_len}, {c.n_joints}, 4), got {tuple(x.shape)}")

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Latent vectors ``(B, D)`` of pose sequences ``(B, L, J, 4)``."""
        self._check(x)
        x = canonical_signs(x)
        _, (h, _) = self.encoder_lstm(x.flatten(2))
        return self.encoder_dense(h[-1])

    def decode_raw(self, z: torch.Tensor) -> torch.Tensor:
        """Unnormalised quaternions ``(B, L, J, 4)`` from latents ``(B, D)`` (the losses need the norm)."""
        c = self.config
        d = self.decoder_dense(z)[:, None].expand(-1, c.seq_len, -1)
        y, _ = self.decoder_lstm(d)
        return self.decoder_out(y).unflatten(-1, (c.n_joints, 4))

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """Unit quaternions ``(B, L, J, 4)`` from latents ``(B, D)``."""
        return F.normalize(self.decode_raw(z), dim=-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Autoencode pose sequences: ``decode(encode(x))``."""
        return self.decode(self.encode(x))


@numba.njit(cache=True, nogil=True)
def _lstm_layer(x, w_in, w_h, bias):
    """Outputs ``(L, H)`` of one LSTM layer over ``x (L, I)`` from zero state, weights transposed
    (``w_in (I, 4H)``, ``w_h (H, 4H)``, PyTorch's gate order: input, forget, cell, output)."""
    n = w_h.shape[0]
    gates_in = np.dot(x, w_in)
    out = np.empty((x.shape[0], n), np.float32)
    h = np.zeros(n, np.float32)
    cell = np.zeros(n, np.float32)
    for t in range(x.shape[0]):
        gates = gates_in[t] + bias + np.dot(h, w_h)
        for k in range(n):
            i = 1 / (1 + np.exp(-gates[k]))
            f = 1 / (1 + np.exp(-gates[n + k]))
            o = 1 / (1 + np.exp(-gates[3 * n + k]))
            cell[k] = f * cell[k] + i * np.tanh(gates[2 * n + k])
            h[k] = o * np.tanh(cell[k])
        out[t] = h
    return out


class WindowCodec:
    """The autoencoder's encode and decode for one window at a time, in NumPy and numba: the engine's path.

    The same arithmetic as `AdversarialAutoencoder.encode` / ``decode`` (float32, agreeing to about 1e-6).
    A batch of one through torch spends most of its time calling operators: at orientation control's ten
    passes per step this takes under half the time (benchmarks/engine_speed.py). The LSTMs run compiled
    without the GIL, so the engine's clock and the devices' threads are not kept waiting while the stepper
    computes (plain NumPy on arrays this small holds the GIL throughout). The weights are copied when the
    codec is made.
    """

    def __init__(self, net: AdversarialAutoencoder):
        self.config = net.config

        def array(t):
            return np.ascontiguousarray(t.detach().cpu().numpy().T, dtype=np.float32)

        def linear(layer):
            return array(layer.weight), array(layer.bias)

        def lstm(module):
            return [(array(getattr(module, f"weight_ih_l{k}")), array(getattr(module, f"weight_hh_l{k}")),
                     array(getattr(module, f"bias_ih_l{k}") + getattr(module, f"bias_hh_l{k}")))
                    for k in range(module.num_layers)]

        self._encoder_lstm, self._decoder_lstm = lstm(net.encoder_lstm), lstm(net.decoder_lstm)
        self._encoder_dense = linear(net.encoder_dense[0]), linear(net.encoder_dense[2])
        self._decoder_dense, self._decoder_out = linear(net.decoder_dense[0]), linear(net.decoder_out)

    @staticmethod
    def _lstm(layers, x: np.ndarray) -> np.ndarray:
        """Outputs ``(L, H)`` of the stacked LSTM over ``x (L, I)``."""
        for w_in, w_h, bias in layers:
            x = _lstm_layer(np.ascontiguousarray(x, dtype=np.float32), w_in, w_h, bias)
        return x

    def encode(self, window: np.ndarray) -> np.ndarray:
        """The latent vector ``(D,)`` of one pose sequence ``(L, J, 4)``."""
        c = self.config
        x = np.asarray(window, dtype=np.float32)
        if x.shape != (c.seq_len, c.n_joints, 4):
            raise ValueError(f"a pose sequence must be ({c.seq_len}, {c.n_joints}, 4), got {x.shape}")
        dots = np.concatenate((x[:1, :, :1], (x[1:] * x[:-1]).sum(-1, keepdims=True)))
        x = x * np.where(dots < 0, np.float32(-1), np.float32(1)).cumprod(0)  # canonical_signs
        h = self._lstm(self._encoder_lstm, x.reshape(c.seq_len, -1))[-1]
        (w1, b1), (w2, b2) = self._encoder_dense
        return np.maximum(h @ w1 + b1, 0) @ w2 + b2

    def decode(self, z: np.ndarray) -> np.ndarray:
        """Unit quaternions ``(L, J, 4)`` from one latent vector ``(D,)``."""
        c = self.config
        z = np.asarray(z, dtype=np.float32)
        if z.shape != (c.latent_dim,):
            raise ValueError(f"a latent vector must be ({c.latent_dim},), got {z.shape}")
        (w1, b1), (w2, b2) = self._decoder_dense, self._decoder_out
        d = np.maximum(z @ w1 + b1, 0)
        q = (self._lstm(self._decoder_lstm, np.broadcast_to(d, (c.seq_len, len(d)))) @ w2 + b2).reshape(c.seq_len, c.n_joints, 4)
        return q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-12)


def autoencoder_losses(model: AdversarialAutoencoder, x, offsets, parents) -> tuple[torch.Tensor, dict, torch.Tensor]:
    """The encoder/decoder's weighted loss, its parts, and the latents (for the discriminator step).

    ``x (B, L, J, 4)`` unit quaternions; ``offsets (P, 3)``, ``parents`` the skeleton for the FK loss.
    The rotation loss is 1 − ⟨q̂, q⟩², zero for q̂ = ±q; the position loss compares FK of the normalised
    output with FK of the input; the norm loss keeps raw outputs near unit length; the prior loss is the
    discriminator's verdict on the encodings, computed with gradients to the encoder.
    """
    c = model.config
    z = model.encode(x)
    raw = model.decode_raw(z)
    q = F.normalize(raw, dim=-1)
    weights = x.new_tensor(c.joint_weights) if c.joint_weights else x.new_ones(c.n_joints)
    rotation = ((1 - (q * x).sum(-1) ** 2) * weights).mean() / weights.mean()
    pos_true = forward_kinematics(x, offsets, parents)
    pos_pred = forward_kinematics(q, offsets, parents)
    position = (((pos_pred - pos_true) / c.position_scale_cm) ** 2).sum(-1).mean()
    norm = ((raw.norm(dim=-1) - 1) ** 2).mean()
    verdict = model.discriminator(z)
    prior = F.binary_cross_entropy_with_logits(verdict, torch.ones_like(verdict))
    total = c.w_rotation * rotation + c.w_position * position + c.w_norm * norm + c.w_prior * prior
    parts = {"rotation": rotation.detach(), "position": position.detach(), "norm": norm.detach(), "prior": prior.detach()}
    return total, parts, z


def discriminator_loss(model: AdversarialAutoencoder, z: torch.Tensor, generator: torch.Generator | None = None):
    """Binary cross-entropy of the discriminator: prior samples are real (1), encodings fake (0)."""
    real = torch.randn(z.shape, generator=generator, dtype=z.dtype).to(z.device)
    logits_real = model.discriminator(real)
    logits_fake = model.discriminator(z.detach())
    return (F.binary_cross_entropy_with_logits(logits_real, torch.ones_like(logits_real))
            + F.binary_cross_entropy_with_logits(logits_fake, torch.zeros_like(logits_fake)))
