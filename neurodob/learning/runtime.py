"""Fast NeuroDOB evaluation for the 100 Hz loop (the controller is :mod:`neurodob.controllers.neurodob`).

:class:`FoldedMLP` is the eval-mode network with everything linear folded into the weights:

* batch norm (running statistics) into the preceding linear layer:
  ``s = gamma / sqrt(running_var + eps)``, ``W' = diag(s) W``, ``b' = s (b - running_mean) + beta``;
* input standardisation ``(x - mu) / sigma`` into the first layer: ``W1'' = W1' diag(1/sigma)``,
  ``b1'' = b1' - W1' (mu / sigma)``;
* target de-standardisation ``y = sigma_t z + mu_t`` into the last layer.

Dropout is the identity in eval mode. One evaluation in the control loop (:meth:`FoldedMLP.run`) is
one call of a compiled (numba) kernel on float64 weights padded to one width, with tanh as a
rational approximation (the one Eigen uses for float32: max abs error 2.6e-7, below the float32
precision the network was trained in); nine numpy calls per evaluation cost ~8 us, the kernel ~4 us.
:meth:`FoldedMLP.batch` evaluates many rows with numpy matrix products and the same tanh, and
:meth:`FoldedMLP.jacobian` gives d delta_c / d s analytically (for the local-linear safeguard,
:mod:`neurodob.learning.safeguard`).

The options of :mod:`neurodob.learning.model` fold too: the linear skip path becomes raw-space
weights ``sigma_t w / sigma`` and a constant; a mirror-symmetric model evaluates the folded network
twice, ``(F(x) - F(M x)) / 2``. The paper's network runs the original kernel unchanged.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Sequence

import numpy as np

from numba import njit

from neurodob.errors import InputError

if TYPE_CHECKING:   # the schema's name in annotations only: train imports torch
    from neurodob.learning.train import Checkpoint

__all__ = ["FoldedMLP", "BoundedCompensation"]

_TANH_CLAMP = 7.90531110763549805  # beyond this the rational tanh is 1 to float32 precision
# fast-math without 'nnan'/'ninf' (a NaN must stay a NaN, not become an arbitrary number) and numpy's
# error model (a division by zero gives inf/NaN instead of raising ZeroDivisionError)
_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(cache=True, fastmath=_FASTMATH, error_model="numpy", inline="always")
def _tanh(x):
    """tanh by a rational approximation (Eigen's float32 kernel): |error| < 3e-7 on all of R."""
    x = min(max(x, -_TANH_CLAMP), _TANH_CLAMP)
    x2 = x * x
    p = ((((((-2.76076847742355e-16 * x2 + 2.00018790482477e-13) * x2 - 8.60467152213735e-11) * x2
            + 5.12229709037114e-08) * x2 + 1.48572235717979e-05) * x2 + 6.37261928875436e-04) * x2
         + 4.89352455891786e-03) * x
    q = ((1.19825839466702e-06 * x2 + 1.18534705686654e-04) * x2 + 2.26843463243900e-03) * x2 + 4.89352518554385e-03
    return p / q


@njit(cache=True, fastmath=_FASTMATH, error_model="numpy")
def _tanh_inplace(z):
    """:func:`_tanh` on every element of the 1-D array ``z``."""
    for k in range(z.shape[0]):
        z[k] = _tanh(z[k])


@njit(cache=True, fastmath=_FASTMATH, error_model="numpy")
def _forward(x, W, b, w_out, b_out, h, z):
    """MLP on one input ``x`` (n_in): hidden layers ``W[l]`` (width x width, [out, in], zero-padded),
    biases ``b[l]``, linear output ``w_out . h + b_out``; ``h``, ``z`` are work buffers (width)."""
    width = W.shape[1]
    n_in = x.shape[0]
    for j in range(width):
        acc = b[0, j]
        for i in range(n_in):
            acc += W[0, j, i] * x[i]
        h[j] = _tanh(acc)
    for layer in range(1, W.shape[0]):
        for j in range(width):
            acc = b[layer, j]
            for i in range(width):
                acc += W[layer, j, i] * h[i]
            z[j] = acc
        for j in range(width):
            h[j] = _tanh(z[j])
    y = b_out
    for i in range(width):
        y += w_out[i] * h[i]
    return y


@njit(cache=True, fastmath=True)
def _forward_general(x, W, b, w_out, b_out, w_lin, h, z):
    """:func:`_forward` plus the linear skip ``w_lin . x``; no hidden layers (``W.shape[0] == 0``) allowed."""
    y = b_out
    n_in = x.shape[0]
    for i in range(n_in):
        y += w_lin[i] * x[i]
    if W.shape[0] == 0:
        return y
    return y + _forward(x, W, b, w_out, 0.0, h, z)


@njit(cache=True, fastmath=True)
def _forward_mirror(x, xm, W, b, w_out, b_out, w_lin, mirror, h, z):
    """Odd part ``(F(x) - F(M x)) / 2`` of :func:`_forward_general`; ``xm`` is a work buffer (n_in)."""
    for i in range(x.shape[0]):
        xm[i] = mirror[i] * x[i]
    return 0.5 * (_forward_general(x, W, b, w_out, b_out, w_lin, h, z)
                  - _forward_general(xm, W, b, w_out, b_out, w_lin, h, z))


class FoldedMLP:
    """Eval-mode NeuroDOB network as float64 matrices; ``f(x)`` maps raw features to delta_c [rad].

    ``weights``/``biases``: the hidden layers and the output layer (empty for a linear model);
    ``linear``: raw-space weights of the linear skip path (None: none); ``offset``: a constant added
    to the output (the linear path's folded centring, or the target mean of a linear model);
    ``mirror``: the mirror signs of an odd model (None: none), which evaluates ``(F(x) - F(Mx)) / 2``.
    """

    def __init__(self, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray], features: Sequence[str],
                 linear: np.ndarray | None = None, offset: float = 0.0, mirror: np.ndarray | None = None):
        self.features = tuple(features)
        self.n_in = len(self.features) if not weights else weights[0].shape[1]
        # hidden layers padded to one width (padded units stay 0: tanh(0) = 0, zero outgoing weights)
        hidden = list(zip(weights[:-1], biases[:-1]))
        width = max([self.n_in] + [W.shape[0] for W, _ in hidden])
        self._W = np.zeros((len(hidden), width, width))
        self._b = np.zeros((len(hidden), width))
        for layer, (W, b) in enumerate(hidden):
            self._W[layer, :W.shape[0], :W.shape[1]] = W
            self._b[layer, :W.shape[0]] = b
        self._w_out = np.zeros(width)
        if weights:
            self._w_out[:weights[-1].shape[1]] = weights[-1][0]
        self._b_out = (float(biases[-1][0]) if weights else 0.0) + float(offset)
        self.linear = None if linear is None else np.asarray(linear, np.float64).reshape(-1).copy()
        self.mirror = None if mirror is None else np.asarray(mirror, np.float64).reshape(-1).copy()
        self._w_lin = self.linear if self.linear is not None else np.zeros(self.n_in)
        self._general = self.linear is not None or not weights
        self._x = np.zeros(self.n_in)
        self._xm = np.zeros(self.n_in)
        self._h = np.zeros(width)
        self._z = np.zeros(width)
        self.weights = [np.array(W) for W in weights]
        self.biases = [np.array(b) for b in biases]

    @classmethod
    def from_checkpoint(cls, ckpt: "Checkpoint") -> "FoldedMLP":
        """Fold a checkpoint (a :class:`neurodob.learning.train.Checkpoint`) into float64 matrices."""
        from neurodob.learning.train import fold_checkpoint

        Ws, bs, linear, offset, mirror = fold_checkpoint(ckpt)
        return cls(Ws, bs, ckpt["features"], linear=linear, offset=offset, mirror=mirror)

    @property
    def input_buffer(self) -> np.ndarray:
        """The input vector (``n_in`` raw features, :attr:`features` order): fill it, then call :meth:`run`."""
        return self._x

    def run(self) -> float:
        """Evaluate on the current contents of :attr:`input_buffer`; returns delta_c [rad]."""
        if self.mirror is not None:
            return _forward_mirror(self._x, self._xm, self._W, self._b, self._w_out, self._b_out, self._w_lin,
                                   self.mirror, self._h, self._z)
        if self._general:
            return _forward_general(self._x, self._W, self._b, self._w_out, self._b_out, self._w_lin, self._h, self._z)
        return _forward(self._x, self._W, self._b, self._w_out, self._b_out, self._h, self._z)

    def __call__(self, x: Sequence[float]) -> float:
        """delta_c [rad] of one raw feature vector (in :attr:`features` order)."""
        self._x[:] = x
        return self.run()

    def _hidden(self, X: np.ndarray) -> list[np.ndarray]:
        """Activations of every hidden layer for the rows of ``X`` (numpy, the kernel's tanh)."""
        acts = []
        h = X
        for W, b in zip(self.weights[:-1], self.biases[:-1]):
            h = np.ascontiguousarray(h @ W.T + b)
            _tanh_inplace(h.reshape(-1))
            acts.append(h)
        return acts

    def _batch_full(self, X: np.ndarray) -> np.ndarray:
        out = np.full(len(X), self._b_out)
        if self.weights:
            out = out + (self._hidden(X)[-1] @ self.weights[-1].T)[:, 0]
        if self.linear is not None:
            out = out + X @ self.linear
        return out

    def batch(self, X: np.ndarray) -> np.ndarray:
        """delta_c [rad] for every row of ``X`` (n x n_in), vectorised (same tanh as :meth:`run`)."""
        X = np.asarray(X, dtype=np.float64)
        if self.mirror is None:
            return self._batch_full(X)
        return 0.5 * (self._batch_full(X) - self._batch_full(X * self.mirror))

    def _jacobian_full(self, X: np.ndarray) -> np.ndarray:
        J = np.zeros((len(X), self.n_in))
        if self.weights:
            acts = self._hidden(X)
            G = np.broadcast_to(self.weights[-1], (len(X), self.weights[-1].shape[1]))
            for W, h in zip(reversed(self.weights[:-1]), reversed(acts)):
                G = (G * (1.0 - h * h)) @ W
            J += G
        if self.linear is not None:
            J += self.linear
        return J

    def jacobian(self, X: np.ndarray) -> np.ndarray:
        """d delta_c / d s [rad per feature unit] at every row of ``X`` (n x n_in), analytic."""
        X = np.asarray(X, dtype=np.float64)
        if self.mirror is None:
            return self._jacobian_full(X)
        return 0.5 * (self._jacobian_full(X) - self._jacobian_full(X * self.mirror) * self.mirror)


class BoundedCompensation:
    """The network with its clamp: ``delta_c = clip(f(s), -epsilon1, epsilon1)`` [rad], for open-loop use."""

    def __init__(self, net: FoldedMLP, epsilon1_rad: float):
        from neurodob.learning.stability import EPSILON1_MAX_RAD

        if not (isinstance(epsilon1_rad, (int, float)) and not isinstance(epsilon1_rad, bool)
                and math.isfinite(epsilon1_rad) and 0 <= epsilon1_rad <= EPSILON1_MAX_RAD):
            raise InputError(f"epsilon1_rad = {epsilon1_rad!r} is out of range; allowed a finite number in "
                             f"[0, {EPSILON1_MAX_RAD:g}] rad")
        self.net = net
        self.epsilon1_rad = float(epsilon1_rad)

    @classmethod
    def from_checkpoint(cls, path, epsilon1_rad: float | None = None) -> "BoundedCompensation":
        """Load checkpoint ``path``; epsilon1 from the checkpoint unless given."""
        from neurodob.learning.train import load_checkpoint

        ckpt = load_checkpoint(path)
        return cls(FoldedMLP.from_checkpoint(ckpt), ckpt["epsilon1_rad"] if epsilon1_rad is None else epsilon1_rad)

    @property
    def features(self) -> tuple:
        """Feature names, in input order."""
        return self.net.features

    def batch(self, S: np.ndarray) -> np.ndarray:
        """Clamped delta_c [rad] for rows of raw features ``S`` (n x features), vectorised."""
        return np.clip(self.net.batch(S), -self.epsilon1_rad, self.epsilon1_rad)
