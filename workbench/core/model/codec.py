"""The autoencoder's configuration, the names and shapes of its weights, and `WindowCodec`: its trained
encode and decode in NumPy and numba, which is how a model plays (no torch; `network` is the torch
network that training fits, docs/design.md §1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..errors import ArrayError, ConfigError, number, setting, whole

#: the decoders a model can have (`ModelConfig.decoder`)
DECODERS = ("repeat", "autoregressive")


@dataclass
class ModelConfig:
    """The autoencoder's shape and its losses' weights; the defaults are the documented ones. Saved in the
    model card.

    The sizes were chosen by measurement (benchmarks/model_speed.py): one encode+decode of one window
    must stay well under a millisecond on one CPU thread, so that ten iterations of joint orientation
    control fit a 50 fps engine step with headroom.

    Parameters
    ----------
    n_joints : int
        Joints of the skeleton (set by `train` from the motion).
    seq_len : int
        Frames of a window, at 50 fps.
    latent_dim, hidden, lstm_layers, dense, disc_hidden : int
        The latent vector's dimensions, LSTM units per layer, LSTM layers, the dense layers' units, the
        discriminator's hidden units.
    w_rotation, w_position, w_norm, w_prior, w_penalty, w_moments, w_blend, w_iterate, w_steady : float
        The losses' weights (0 leaves a loss out); each field's help says what its loss measures.
    position_scale_cm, blend_scale_cm : float
        The position and blend losses are mean squared errors in units of these.
    joint_weights : tuple of float or None
        Per joint, for the rotation loss; None: all 1.
    decoder : str
        "repeat": the latent's dense code repeated over the frames into the LSTM; "autoregressive": the
        code beside the previous frame's decoded pose, frame by frame (the paper's word for it).
    """

    n_joints: int = setting(13, "joints of the skeleton (set from the motion)")
    seq_len: int = setting(8, "frames of a window, at 50 fps")
    latent_dim: int = setting(32, "dimensions of the latent vector a window is encoded to")
    hidden: int = setting(96, "LSTM units per layer")
    lstm_layers: int = setting(1, "LSTM layers in the encoder and in the decoder")
    dense: int = setting(96, "units of the dense layers between the LSTMs and the latent vector")
    disc_hidden: int = setting(128, "units of the discriminator's hidden layers")
    w_rotation: float = setting(4.0, "weight of the rotation loss")
    w_position: float = setting(0.5, "weight of the forward-kinematics position loss")
    w_norm: float = setting(0.1, "weight of the loss that keeps decoded quaternions of unit length")
    w_prior: float = setting(0.3, "weight of the adversarial loss that pulls the latents toward the Gaussian prior")
    position_scale_cm: float = setting(10.0, "the position loss is the mean squared error in units of this")
    w_penalty: float = setting(
        0.0,
        "weight of the discriminator's gradient penalty on prior samples (R1): its slope "
        "where the prior lies kept small, so that a faster discriminator does not swing the game",
    )
    w_moments: float = setting(
        0.0,
        "weight of a moment-matching term beside the adversarial one: each latent "
        "dimension's batch mean toward 0 and standard deviation toward 1, as the prior's",
    )
    w_blend: float = setting(
        0.0,
        "weight of the loss on three consecutive windows blended as the stream blends them: "
        "their joints' acceleration against the recording's, so that overlapping windows agree",
    )
    blend_scale_cm: float = setting(1.0, "the blend loss is the mean squared acceleration error (cm per frame²) in units of this")
    w_iterate: float = setting(
        0.0,
        "weight of the loss on a second pass: each decoded window is autoencoded again and "
        "compared with the recording, so that iterating (enc > 1) stays near the motion",
    )
    w_steady: float = setting(
        0.0,
        "weight of the loss on two windows a hop apart under a control: one joint held at one orientation "
        "in both and one latent shift added to both, their decoded overlap compared, so that consecutive "
        "windows agree while a joint is held or reaches",
    )
    joint_weights: tuple[float, ...] | None = setting(None, "per joint, for the rotation loss; None: all 1")
    decoder: str = setting(
        "repeat",
        "the decoder: repeat (the latent's code repeated over the frames into the LSTM) or autoregressive "
        "(each frame's decoded pose fed back beside the code as the next frame's input)",
    )

    def __post_init__(self):
        ConfigError.check(
            self,
            {
                **{name: whole(1) for name in ("n_joints", "latent_dim", "hidden", "lstm_layers", "dense", "disc_hidden")},
                "seq_len": whole(2),  # a window of one frame has no hop to blend over
                **{
                    name: number(0.0)
                    for name in (
                        "w_rotation",
                        "w_position",
                        "w_norm",
                        "w_prior",
                        "w_penalty",
                        "w_moments",
                        "w_blend",
                        "w_iterate",
                        "w_steady",
                    )
                },
                **{name: number(0.0, above=True) for name in ("position_scale_cm", "blend_scale_cm")},
                "decoder": (lambda v: v in DECODERS, f"must be one of {', '.join(DECODERS)}"),
                "joint_weights": (
                    lambda v: v is None or (len(v) == self.n_joints and all(number(0.0)[0](w) for w in v)),
                    f"must be None or {self.n_joints} numbers (one a joint) of at least 0",
                ),
            },
        )
        if self.joint_weights is not None:
            self.joint_weights = tuple(float(w) for w in self.joint_weights)

    @property
    def hop(self) -> int:
        """Frames between consecutive windows in the stream the blend loss trains for (the engine's default)."""
        return max(1, self.seq_len // 2)

    @property
    def fed_back(self) -> int:
        """Inputs of the decoder's LSTM beside the latent's code: the previous frame's pose, if autoregressive."""
        return self.n_joints * 4 if self.decoder == "autoregressive" else 0

    @property
    def training_frames(self) -> int:
        """Frames of a training sequence: one window; with the blend loss three windows a hop apart, with the
        steady loss alone two."""
        return self.seq_len + (2 if self.w_blend > 0 else 1 if self.w_steady > 0 else 0) * self.hop


def weight_shapes(config: ModelConfig) -> dict[str, tuple[int, ...]]:
    """The network's weights by name (torch's ``state_dict`` names, the order it keeps them in) with their shapes."""
    c, pose = config, config.n_joints * 4

    def lstm(name, inputs):
        shapes = {}
        for k in range(c.lstm_layers):
            shapes.update(
                {
                    f"{name}.weight_ih_l{k}": (4 * c.hidden, inputs if k == 0 else c.hidden),
                    f"{name}.weight_hh_l{k}": (4 * c.hidden, c.hidden),
                    f"{name}.bias_ih_l{k}": (4 * c.hidden,),
                    f"{name}.bias_hh_l{k}": (4 * c.hidden,),
                }
            )
        return shapes

    def linear(name, inputs, outputs):
        return {f"{name}.weight": (outputs, inputs), f"{name}.bias": (outputs,)}

    return {
        **lstm("encoder_lstm", pose),
        **linear("encoder_dense.0", c.hidden, c.dense),
        **linear("encoder_dense.2", c.dense, c.latent_dim),
        **linear("decoder_dense.0", c.latent_dim, c.dense),
        **lstm("decoder_lstm", c.dense + c.fed_back),
        **linear("decoder_out", c.hidden, pose),
        **linear("discriminator.0", c.latent_dim, c.disc_hidden),
        **linear("discriminator.2", c.disc_hidden, c.disc_hidden),
        **linear("discriminator.4", c.disc_hidden, 1),
    }


@numba.njit(cache=True, nogil=True)
def _lstm_cell(g_in, g, bias, h, cell):
    """One LSTM step in place: ``h, cell (N, H)`` from the gates of the input ``g_in`` and of the state ``g``
    ``(N, 4H)`` (PyTorch's gate order: input, forget, cell, output)."""
    n = h.shape[1]
    for b in range(h.shape[0]):
        for k in range(n):
            i = 1 / (1 + np.exp(-(g_in[b, k] + bias[k] + g[b, k])))
            f = 1 / (1 + np.exp(-(g_in[b, n + k] + bias[n + k] + g[b, n + k])))
            o = 1 / (1 + np.exp(-(g_in[b, 3 * n + k] + bias[3 * n + k] + g[b, 3 * n + k])))
            cell[b, k] = f * cell[b, k] + i * np.tanh(g_in[b, 2 * n + k] + bias[2 * n + k] + g[b, 2 * n + k])
            h[b, k] = o * np.tanh(cell[b, k])


@numba.njit(cache=True, nogil=True)
def _lstm_layer(x, w_in, w_h, bias):
    """Outputs ``(N, L, H)`` of one LSTM layer over ``x (N, L, I)`` from zero state, weights transposed
    (``w_in (I, 4H)``, ``w_h (H, 4H)``)."""
    batch, steps, n = x.shape[0], x.shape[1], w_h.shape[0]
    gates_in = np.dot(x.reshape(batch * steps, x.shape[2]), w_in).reshape(batch, steps, 4 * n)
    out = np.empty((batch, steps, n), np.float32)
    h = np.zeros((batch, n), np.float32)
    cell = np.zeros((batch, n), np.float32)
    for t in range(steps):
        _lstm_cell(gates_in[:, t], np.dot(h, w_h), bias, h, cell)
        out[:, t] = h
    return out


@numba.njit(cache=True, nogil=True)
def _decode_fed_back(d, layers_in, layers_h, biases, w_out, b_out, steps, n_joints):
    """The autoregressive decoder's frames ``(N, L, J·4)``, unnormalised: each step's input is the code ``d``
    beside the previous frame's pose (zeros before the first), normalised, in the hemisphere w ≥ 0 (as
    `network.AdversarialAutoencoder` feeds it back)."""
    batch, hidden = d.shape[0], layers_h[0].shape[0]
    hs = [np.zeros((batch, hidden), np.float32) for _ in layers_h]
    cells = [np.zeros((batch, hidden), np.float32) for _ in layers_h]
    previous = np.zeros((batch, n_joints * 4), np.float32)
    out = np.empty((batch, steps, n_joints * 4), np.float32)
    for t in range(steps):
        x = np.concatenate((d, previous), axis=1)
        for k in range(len(layers_h)):
            _lstm_cell(np.dot(x, layers_in[k]), np.dot(hs[k], layers_h[k]), biases[k], hs[k], cells[k])
            x = hs[k]
        raw = np.dot(x, w_out) + b_out
        out[:, t] = raw
        for b in range(batch):
            for j in range(n_joints):
                q = raw[b, 4 * j : 4 * j + 4]
                scale = 1 / max(np.sqrt((q * q).sum()), 1e-12)
                previous[b, 4 * j : 4 * j + 4] = q * (-scale if q[0] < 0 else scale)
    return out


class WindowCodec:
    """The autoencoder's encode and decode in NumPy and numba, from its weights: how every model plays.

    The same arithmetic as the torch network's ``encode`` / ``decode`` (float32, agreeing to about 1e-6).
    A batch of one through torch spends most of its time calling operators: at orientation control's ten
    passes per step this takes under half the time (benchmarks/engine_speed.py). The LSTMs run compiled
    without the GIL, so the engine's clock and the devices' threads are not kept waiting while the stepper
    computes (plain NumPy on arrays this small holds the GIL throughout). ``weights`` are arrays by the
    names of `weight_shapes`; they are copied when the codec is made.
    """

    def __init__(self, config: ModelConfig, weights):
        self.config = config

        def array(name):
            return np.ascontiguousarray(np.asarray(weights[name]).T, dtype=np.float32)

        def linear(name):
            return array(f"{name}.weight"), array(f"{name}.bias")

        def lstm(name):
            return [
                (
                    array(f"{name}.weight_ih_l{k}"),
                    array(f"{name}.weight_hh_l{k}"),
                    array(f"{name}.bias_ih_l{k}") + array(f"{name}.bias_hh_l{k}"),
                )
                for k in range(config.lstm_layers)
            ]

        self._encoder_lstm, self._decoder_lstm = lstm("encoder_lstm"), lstm("decoder_lstm")
        self._encoder_dense = linear("encoder_dense.0"), linear("encoder_dense.2")
        self._decoder_dense, self._decoder_out = linear("decoder_dense.0"), linear("decoder_out")
        if config.decoder == "autoregressive":  # the layers' input, state and bias weights, each a list numba takes
            self._fed_back_layers = tuple(numba.typed.List([layer[k] for layer in self._decoder_lstm]) for k in range(3))

    @staticmethod
    def _lstm(layers, x: np.ndarray) -> np.ndarray:
        """Outputs ``(N, L, H)`` of the stacked LSTM over ``x (N, L, I)``."""
        for w_in, w_h, bias in layers:
            x = _lstm_layer(np.ascontiguousarray(x, dtype=np.float32), w_in, w_h, bias)
        return x

    def encode_batch(self, windows: np.ndarray) -> np.ndarray:
        """Latent vectors ``(N, D)`` of pose sequences ``(N, L, J, 4)`` (float32)."""
        c = self.config
        x = np.asarray(windows, dtype=np.float32)
        if x.ndim != 4 or x.shape[1:] != (c.seq_len, c.n_joints, 4):
            raise ArrayError(f"pose sequences must be (N, {c.seq_len}, {c.n_joints}, 4), got {x.shape}")
        dots = np.concatenate((x[:, :1, :, :1], (x[:, 1:] * x[:, :-1]).sum(-1, keepdims=True)), axis=1)
        x = x * np.where(dots < 0, np.float32(-1), np.float32(1)).cumprod(1)  # network.canonical_signs
        h = self._lstm(self._encoder_lstm, x.reshape(len(x), c.seq_len, -1))[:, -1]
        (w1, b1), (w2, b2) = self._encoder_dense
        return np.maximum(h @ w1 + b1, 0) @ w2 + b2

    def decode_batch(self, z: np.ndarray) -> np.ndarray:
        """Unit quaternions ``(N, L, J, 4)`` from latent vectors ``(N, D)`` (float32)."""
        c = self.config
        z = np.asarray(z, dtype=np.float32)
        if z.ndim != 2 or z.shape[1] != c.latent_dim:
            raise ArrayError(f"latent vectors must be (N, {c.latent_dim}), got {z.shape}")
        (w1, b1), (w2, b2) = self._decoder_dense, self._decoder_out
        d = np.maximum(z @ w1 + b1, 0)
        if c.decoder == "autoregressive":
            q = _decode_fed_back(np.ascontiguousarray(d), *self._fed_back_layers, w2, b2, c.seq_len, c.n_joints)
            q = q.reshape(len(z), c.seq_len, c.n_joints, 4)
        else:
            y = self._lstm(self._decoder_lstm, np.repeat(d[:, None], c.seq_len, axis=1))
            q = (y @ w2 + b2).reshape(len(z), c.seq_len, c.n_joints, 4)
        return q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-12)

    def encode(self, window: np.ndarray) -> np.ndarray:
        """The latent vector ``(D,)`` of one pose sequence ``(L, J, 4)``."""
        c = self.config
        x = np.asarray(window, dtype=np.float32)
        if x.shape != (c.seq_len, c.n_joints, 4):
            raise ArrayError(f"a pose sequence must be ({c.seq_len}, {c.n_joints}, 4), got {x.shape}")
        return self.encode_batch(x[None])[0]

    def decode(self, z: np.ndarray) -> np.ndarray:
        """Unit quaternions ``(L, J, 4)`` from one latent vector ``(D,)``."""
        z = np.asarray(z, dtype=np.float32)
        if z.shape != (self.config.latent_dim,):
            raise ArrayError(f"a latent vector must be ({self.config.latent_dim},), got {z.shape}")
        return self.decode_batch(z[None])[0]
