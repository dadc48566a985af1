"""The adversarial autoencoder as a torch network, and its losses: what training needs (docs/design.md §1).

Encoder: LSTM layers over the sequence → dense → latent (linear: the latent may be negative). Decoder:
dense → repeated over the sequence → LSTM layers → per-frame pose; or, autoregressive, the dense code beside
the previous frame's pose into the LSTM frame by frame (trained with the recording's pose fed back at first,
teacher forcing, and then its own). Discriminator: an MLP on latent
vectors that tells samples of the prior N(0, I) from encodings; its verdict, with gradients, is the
encoder's adversarial loss, so the prior really shapes the latent space. Playing never imports this
module: a trained network's weights are played by `workbench.core.model.WindowCodec` in NumPy. No I/O here.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ..errors import ArrayError
from ..fk import forward_kinematics
from ..motion.blend import hann_window
from .codec import ModelConfig


def canonical_signs(x: torch.Tensor) -> torch.Tensor:
    """Choose the sign of each joint's quaternions per window: w ≥ 0 on the first frame, continuous after.

    q and −q are one rotation; fixing the sign this way gives the encoder one input per pose sequence.
    ``x (B, L, J, 4)``.
    """
    dots = (x[:, 1:] * x[:, :-1]).sum(-1, keepdim=True)
    steps = torch.where(dots < 0, -1.0, 1.0).to(x.dtype)
    first = torch.where(x[:, :1, :, :1] < 0, -1.0, 1.0).to(x.dtype)
    return x * torch.cumprod(torch.cat((first, steps), dim=1), dim=1)


def hemisphere(q: torch.Tensor) -> torch.Tensor:
    """Each quaternion with w ≥ 0: the one sign the autoregressive decoder is fed its poses in."""
    return q * torch.where(q[..., :1] < 0, -1.0, 1.0).to(q.dtype)


class AdversarialAutoencoder(nn.Module):
    """Pose sequences ``(B, L, J, 4)`` ↔ latent vectors ``(B, D)``, and the prior's discriminator."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        c = self.config = config
        pose = c.n_joints * 4
        self.encoder_lstm = nn.LSTM(pose, c.hidden, c.lstm_layers, batch_first=True)
        self.encoder_dense = nn.Sequential(nn.Linear(c.hidden, c.dense), nn.ReLU(), nn.Linear(c.dense, c.latent_dim))
        self.decoder_dense = nn.Sequential(nn.Linear(c.latent_dim, c.dense), nn.ReLU())
        self.decoder_lstm = nn.LSTM(c.dense + c.fed_back, c.hidden, c.lstm_layers, batch_first=True)
        self.decoder_out = nn.Linear(c.hidden, pose)
        self.discriminator = nn.Sequential(
            nn.Linear(c.latent_dim, c.disc_hidden), nn.ELU(),
            nn.Linear(c.disc_hidden, c.disc_hidden), nn.ELU(),
            nn.Linear(c.disc_hidden, 1),
        )  # fmt: skip

    def _check(self, x):
        c = self.config
        if x.dim() != 4 or tuple(x.shape[1:]) != (c.seq_len, c.n_joints, 4):
            raise ArrayError(f"pose sequences must be (B, {c.seq_len}, {c.n_joints}, 4), got {tuple(x.shape)}")

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Latent vectors ``(B, D)`` of pose sequences ``(B, L, J, 4)``."""
        self._check(x)
        x = canonical_signs(x)
        _, (h, _) = self.encoder_lstm(x.flatten(2))
        return self.encoder_dense(h[-1])

    def decode_raw(self, z: torch.Tensor, teacher: torch.Tensor | None = None, forcing: float = 0.0, generator=None, frames=None):
        """Unnormalised quaternions ``(B, L, J, 4)`` from latents ``(B, D)`` (the losses need the norm); with
        ``frames``, only a window's first ``frames``: the decoder runs forward in time, so they are the same.

        An autoregressive decoder is fed, frame by frame, the previous frame's pose: with probability
        ``forcing`` (per window and frame) the recording's, ``teacher (B, L, J, 4)``, else its own."""
        c = self.config
        frames = c.seq_len if frames is None else frames
        d = self.decoder_dense(z)
        if c.decoder == "repeat":
            y, _ = self.decoder_lstm(d[:, None].expand(-1, frames, -1))
            return self.decoder_out(y).unflatten(-1, (c.n_joints, 4))
        forced = teacher is not None and forcing > 0
        if forced:
            teacher = hemisphere(teacher).flatten(2)
        previous, state, poses = d.new_zeros(len(d), c.fed_back), None, []
        for t in range(frames):
            y, state = self.decoder_lstm(torch.cat((d, previous), -1)[:, None], state)
            poses.append(self.decoder_out(y[:, 0]).unflatten(-1, (c.n_joints, 4)))
            previous = hemisphere(F.normalize(poses[-1], dim=-1)).flatten(1)
            if forced:
                use = torch.rand(len(d), 1, generator=generator).to(d.device) < forcing
                previous = torch.where(use, teacher[:, t], previous)
        return torch.stack(poses, 1)

    def decode(self, z: torch.Tensor, frames=None) -> torch.Tensor:
        """Unit quaternions ``(B, L, J, 4)`` from latents ``(B, D)``; with ``frames``, a window's first ``frames``."""
        return F.normalize(self.decode_raw(z, frames=frames), dim=-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Autoencode pose sequences: ``decode(encode(x))``."""
        return self.decode(self.encode(x))


def autoencoder_losses(
    model: AdversarialAutoencoder, x, offsets, parents, forcing: float = 0.0, generator=None
) -> tuple[torch.Tensor, dict, torch.Tensor]:
    """The encoder/decoder's weighted loss, its parts, and the latents (for the discriminator step).

    ``x (B, S, J, 4)`` unit quaternions, ``S = config.training_frames``; ``offsets (P, 3)``, ``parents``
    the skeleton for the FK loss. The rotation loss is 1 − ⟨q̂, q⟩², zero for q̂ = ±q; the position loss
    compares FK of the normalised output with FK of the input; the norm loss keeps raw outputs near unit
    length; the prior loss is the discriminator's verdict on the encodings, computed with gradients to the
    encoder. An autoregressive decoder is fed the recording's previous frame with probability ``forcing``
    (teacher forcing), else its own. With ``w_blend``, each sequence is three windows a hop apart, all three trained on, and the
    blend loss compares the acceleration of their blend (`blend_loss`) with the recording's. With
    ``w_iterate``, the decoded windows go through the network a second time and that output's losses
    (rotation, position and, with ``w_blend``, blend) are added, weighted as the first pass's. With
    ``w_steady``, each sequence is (at least) two windows a hop apart: the first is trained on, and some
    pairs run under a control for `steady_loss`.
    """
    c = model.config
    sequences = x
    if c.w_blend > 0:
        x = torch.stack([x[:, k * c.hop : k * c.hop + c.seq_len] for k in range(3)], dim=1).flatten(0, 1)
    else:
        x = x[:, : c.seq_len]
    z = model.encode(x)
    raw = model.decode_raw(z, x, forcing, generator)
    q = F.normalize(raw, dim=-1)
    weights = x.new_tensor(c.joint_weights) if c.joint_weights else x.new_ones(c.n_joints)
    pos_true = forward_kinematics(x, offsets, parents)

    def errors(q):  # rotation and position error of decoded windows q against x
        rotation = ((1 - (q * x).sum(-1) ** 2) * weights).mean() / weights.mean()
        return rotation, (((forward_kinematics(q, offsets, parents) - pos_true) / c.position_scale_cm) ** 2).sum(-1).mean()

    rotation, position = errors(q)
    norm = ((raw.norm(dim=-1) - 1) ** 2).mean()
    verdict = model.discriminator(z)
    prior = F.binary_cross_entropy_with_logits(verdict, torch.ones_like(verdict))
    total = c.w_rotation * rotation + c.w_position * position + c.w_norm * norm + c.w_prior * prior
    parts = {"rotation": rotation.detach(), "position": position.detach(), "norm": norm.detach(), "prior": prior.detach()}
    if c.w_moments > 0:
        moments = (z.mean(0) ** 2 + (z.std(0) - 1) ** 2).mean()
        total = total + c.w_moments * moments
        parts["moments"] = moments.detach()
    if c.w_iterate > 0:  # the second pass, as the engine iterates: the decoded window autoencoded again
        again = F.normalize(model.decode_raw(model.encode(q)), dim=-1)
        rotation_again, position_again = errors(again)
        iterate = c.w_rotation * rotation_again + c.w_position * position_again
        if c.w_blend > 0:  # and its overlapping windows agreeing as the first pass's must
            iterate = iterate + c.w_blend * blend_loss(c, again.unflatten(0, (-1, 3)), sequences, offsets, parents)
        total = total + c.w_iterate * iterate
        parts["iterate"] = iterate.detach()
    if c.w_blend > 0:
        blend = blend_loss(c, q.unflatten(0, (-1, 3)), sequences, offsets, parents)
        total = total + c.w_blend * blend
        parts["blend"] = blend.detach()
    if c.w_steady > 0:
        steady = steady_loss(model, sequences, z.detach(), offsets, parents, generator)
        total = total + c.w_steady * steady
        parts["steady"] = steady.detach()
    return total, parts, z


def steady_loss(model: AdversarialAutoencoder, sequences, z, offsets, parents, generator=None) -> torch.Tensor:
    """`overlap_disagreement` of two windows a hop apart, decoded as the engine decodes them under a control.

    Each of ``sequences (B, S, J, 4)`` gives its first two windows, with one joint held in both (`hold_a_joint`),
    as joint orientation control writes it in; one shift is added to both encodings: the difference of two
    of the batch's encodings ``z (B, D)`` times a random share, as position control adds the difference of
    two places' encodings. Where the two decodings disagree on the frames they share, the stream trembles at
    the hop rate under that control (docs/design.md §4); a model trained on each window alone never sees it.
    A quarter of the batch's pairs validated worse and trembled more (models/README.md, *A body that stays
    smooth under control*).
    """
    c, n = model.config, len(sequences)
    pairs = torch.stack([sequences[:, : c.seq_len], sequences[:, c.hop : c.hop + c.seq_len]], dim=1)
    pairs = hold_a_joint(pairs, sequences, generator)
    picks = torch.randint(0, len(z), (2, n), generator=generator).to(z.device)
    shift = (z[picks[0]] - z[picks[1]]) * torch.rand(n, 1, generator=generator).to(z)
    latents = model.encode(pairs.flatten(0, 1)).unflatten(0, (n, 2)) + shift[:, None]
    # the frames the two share, the first's from the hop on and the second's as many: the second's are decoded alone
    shared = model.decode(latents[:, 0])[:, c.hop :], model.decode(latents[:, 1], c.seq_len - c.hop)
    return overlap_disagreement(c, torch.stack(shared, 1), offsets, parents)


def hold_a_joint(pairs: torch.Tensor, batch: torch.Tensor, generator=None) -> torch.Tensor:
    """``pairs (n, 2, L, J, 4)`` with one joint of each pair (not the root) at one orientation in every frame of
    both windows: the orientation that joint has in a random frame of ``batch (B, S, J, 4)``."""
    n, n_joints = len(pairs), pairs.shape[-2]
    joint = torch.randint(1, n_joints, (n,), generator=generator)
    donor = torch.randint(0, len(batch), (n,), generator=generator)
    frame = torch.randint(0, pairs.shape[2], (n,), generator=generator)
    held = batch[donor, frame, joint]  # (n, 4)
    mine = F.one_hot(joint, n_joints).bool().to(pairs.device)[:, None, None, :, None]
    return torch.where(mine, held[:, None, None, None, :], pairs)


def overlap_disagreement(c: ModelConfig, shared: torch.Tensor, offsets, parents) -> torch.Tensor:
    """Mean squared distance, in units of ``position_scale_cm``, between the points of ``shared (n, 2, F, J, 4)``:
    the ``F = L − hop`` frames that two windows a hop apart share, as each decodes them, where the stream blends them."""
    points = forward_kinematics(shared, offsets, parents)
    return (((points[:, 0] - points[:, 1]) / c.position_scale_cm) ** 2).sum(-1).mean()


def blend_loss(c: ModelConfig, decoded: torch.Tensor, sequences: torch.Tensor, offsets, parents) -> torch.Tensor:
    """Mean squared error of the joints' acceleration where three decoded windows overlap as the stream
    blends them, against the recording's, in units of ``blend_scale_cm`` per frame².

    ``decoded (B, 3, L, J, 4)``: the windows at frames 0, H and 2H of ``sequences (B, L + 2H, J, 4)``. The
    overlaps are mixed with the blender's Hann weights (normalised linear interpolation, which SLERP is
    close to at these angles): frames H .. 3H − 1 (for an odd L the blender also weighs, a little, a window's
    last frame against the one after next's first). Where consecutive windows disagree the mix wobbles at
    the hop rate; this is the loss that sees it (docs/design.md §2).
    """
    hop, window = c.hop, hann_weights(c.seq_len, decoded)
    # a window's frames from the hop on meet the next window's first frames: its hop .. 2 hop − 1 with the next's 0 .. hop − 1
    second_halves, first_halves = decoded[:, :-1, hop : 2 * hop], decoded[:, 1:, :hop]
    sign = torch.where((second_halves * first_halves).sum(-1, keepdim=True) < 0, -1.0, 1.0)
    mixed = window[hop : 2 * hop, None, None] * second_halves + window[:hop, None, None] * sign * first_halves
    blended = F.normalize(mixed, dim=-1).flatten(1, 2)
    truth = sequences[:, hop : hop + blended.shape[1]]

    def acceleration(q):
        p = forward_kinematics(q, offsets, parents)
        return p[:, 2:] - 2 * p[:, 1:-1] + p[:, :-2]

    return (((acceleration(blended) - acceleration(truth)) / c.blend_scale_cm) ** 2).sum(-1).mean()


def hann_weights(length: int, like: torch.Tensor) -> torch.Tensor:
    """The blender's window (`workbench.core.blend.hann_window`) as a tensor like ``like``."""
    return torch.as_tensor(hann_window(length), dtype=like.dtype, device=like.device)


def discriminator_loss(model: AdversarialAutoencoder, z: torch.Tensor, generator: torch.Generator | None = None):
    """Binary cross-entropy of the discriminator: prior samples are real (1), encodings fake (0); with
    ``w_penalty``, plus half that times the mean squared gradient of its logit at the prior samples (R1)."""
    penalty = model.config.w_penalty
    real = torch.randn(z.shape, generator=generator, dtype=z.dtype).to(z.device).requires_grad_(penalty > 0)
    logits_real = model.discriminator(real)
    logits_fake = model.discriminator(z.detach())
    loss = F.binary_cross_entropy_with_logits(logits_real, torch.ones_like(logits_real)) + F.binary_cross_entropy_with_logits(
        logits_fake, torch.zeros_like(logits_fake)
    )
    if penalty > 0:
        (slope,) = torch.autograd.grad(logits_real.sum(), real, create_graph=True)
        loss = loss + 0.5 * penalty * (slope**2).sum(-1).mean()
    return loss


def weights_of(net: AdversarialAutoencoder) -> dict[str, np.ndarray]:
    """The network's weights as NumPy arrays by name (a copy): what a `Model` plays and saves."""
    return {name: tensor.detach().cpu().numpy().copy() for name, tensor in net.state_dict().items()}


def network_from_weights(config: ModelConfig, weights) -> AdversarialAutoencoder:
    """A torch network holding ``weights`` (arrays by name), for training on from them or comparing."""
    net = AdversarialAutoencoder(config)
    net.load_state_dict({name: torch.from_numpy(np.array(value)) for name, value in weights.items()})
    return net.eval()
