"""Neural-network mappings from strains to contact: the report's network and a trainable one.

ROS-free.

*Report network* (report §5.2, eqs 5.52-5.54), finger 1, reproduced exactly as printed. Its
domain is the report's bench: F_x = F_y = 0, inputs the readings of gauges 1-3 in bench units
(not SI strain; the unit is not recoverable), normalised ``xi_i = (eps_i + 20) / 300``; outputs
in the report's units, force 0-25 and positions 1-9 on the face with (5, 5) its centre:

    F_z = 25 / (1 + exp(-2.2 + 19.4 xi1 - 20.8 xi2 - 0.8 xi3))
    d_y =  8 / (1 + exp(-2.2 - 109.8 xi1 + 85.5 xi2 + 2.3 xi3)) + 1
    d_x =  8 / (1 + exp( 1.3 + 11.7 xi1 - 22.6 xi2 + 31.3 xi3)) + 1

*Trainable network*: one hidden tanh layer (Cybenko: one suffices), inputs the eight strains
standardised, outputs standardised targets, fitted by L-BFGS on mean squared error (optionally
weighted per output) with an L2 penalty. Saved as .npz with its scalings, names and metadata;
:meth:`OneHiddenLayerNetwork.load` raises :class:`ModelFileError` naming the file when it is
missing or unreadable.
"""

from __future__ import annotations

import json
import pathlib
import zipfile
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

REPORT_INPUT_OFFSET = 20.0
REPORT_INPUT_SCALE = 300.0
DEFAULT_MODEL_FILE = pathlib.Path(__file__).resolve().parent / 'models' / 'contact_nn.npz'
MODEL_FORMAT = 'gripper_estimation.one_hidden_layer/1'


def _logistic(z):
    return 1.0 / (1.0 + np.exp(-np.asarray(z, dtype=float)))


def report_network_inputs(bench_readings) -> np.ndarray:
    """xi_i = (eps_i + 20) / 300 of gauges 1-3 (bench units), shape (..., 3)."""
    return (np.asarray(bench_readings, dtype=float) + REPORT_INPUT_OFFSET) / REPORT_INPUT_SCALE


def report_network(bench_readings) -> np.ndarray:
    """Eqs 5.52-5.54: (F_z, d_y, d_x) in the report's units from gauges 1-3 in bench units."""
    xi = report_network_inputs(bench_readings)
    x1, x2, x3 = xi[..., 0], xi[..., 1], xi[..., 2]
    force = 25.0 / (1.0 + np.exp(-2.2 + 19.4 * x1 - 20.8 * x2 - 0.8 * x3))
    dy = 8.0 / (1.0 + np.exp(-2.2 - 109.8 * x1 + 85.5 * x2 + 2.3 * x3)) + 1.0
    dx = 8.0 / (1.0 + np.exp(1.3 + 11.7 * x1 - 22.6 * x2 + 31.3 * x3)) + 1.0
    return np.stack([force, dy, dx], axis=-1)


class ModelFileError(ValueError):
    """A network file is missing, unreadable or not a network of this format."""


def write_npz(path: pathlib.Path, **arrays: np.ndarray) -> None:
    """Write arrays to a compressed .npz file, creating its folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('wb') as stream:
        np.savez_compressed(stream, **arrays)


def read_npz(path: pathlib.Path, what: str) -> dict[str, np.ndarray]:
    """All arrays of an .npz file; ModelFileError naming ``what`` and the file if it is
    missing or unreadable (no pickles are loaded)."""
    if not path.is_file():
        raise ModelFileError(f'{what} {path} does not exist')
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise ModelFileError(f'{what} {path} is unreadable: {error}') from error


@dataclass
class OneHiddenLayerNetwork:
    """y = out_mean + out_scale (W2 tanh(W1 x_n + b1) + b2), x_n = (x - in_mean) / in_scale.

    One hidden tanh layer; the scalings, output names and metadata travel with the weights.
    """

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    input_mean: np.ndarray
    input_scale: np.ndarray
    output_mean: np.ndarray
    output_scale: np.ndarray
    output_names: tuple[str, ...]
    metadata: dict = field(default_factory=dict)

    @property
    def hidden_units(self) -> int:
        return self.w1.shape[0]

    def predict(self, inputs) -> np.ndarray:
        """Outputs (..., O) in SI for inputs (..., I)."""
        x = (np.asarray(inputs, dtype=float) - self.input_mean) / self.input_scale
        hidden = np.tanh(x @ self.w1.T + self.b1)
        return self.output_mean + self.output_scale * (hidden @ self.w2.T + self.b2)

    def jacobian(self, inputs) -> np.ndarray:
        """d outputs / d inputs (O, I) at one input vector (analytic)."""
        x = (np.asarray(inputs, dtype=float) - self.input_mean) / self.input_scale
        hidden = np.tanh(self.w1 @ x + self.b1)
        inner = (self.w2 * (1.0 - hidden * hidden)) @ self.w1
        return self.output_scale[:, None] * inner / self.input_scale[None, :]

    def save(self, path: str | pathlib.Path) -> pathlib.Path:
        path = pathlib.Path(path)
        write_npz(path, format=np.array(MODEL_FORMAT), w1=self.w1, b1=self.b1, w2=self.w2,
                  b2=self.b2, input_mean=self.input_mean, input_scale=self.input_scale,
                  output_mean=self.output_mean, output_scale=self.output_scale,
                  output_names=np.array(self.output_names),
                  metadata=np.array(json.dumps(self.metadata)))
        return path

    @classmethod
    def load(cls, path: str | pathlib.Path) -> OneHiddenLayerNetwork:
        path = pathlib.Path(path)
        data = read_npz(path, 'network model file')
        if str(data.get('format')) != MODEL_FORMAT:
            raise ModelFileError(f'network model file {path} has format '
                                 f'{str(data.get("format"))!r}, expected {MODEL_FORMAT!r}')
        try:
            network = cls(
                w1=data['w1'], b1=data['b1'], w2=data['w2'], b2=data['b2'],
                input_mean=data['input_mean'], input_scale=data['input_scale'],
                output_mean=data['output_mean'], output_scale=data['output_scale'],
                output_names=tuple(str(n) for n in data['output_names']),
                metadata=json.loads(str(data['metadata'])),
            )
        except (KeyError, ValueError) as error:
            raise ModelFileError(f'network model file {path} is unreadable: {error}') from error
        hidden, inputs = network.w1.shape
        shapes_ok = (
            network.b1.shape == (hidden,)
            and network.w2.shape[1] == hidden
            and network.b2.shape == network.w2.shape[:1]
            and network.input_mean.shape == network.input_scale.shape == (inputs,)
            and network.output_mean.shape == network.output_scale.shape == network.b2.shape
            and len(network.output_names) == network.b2.shape[0]
        )
        if not shapes_ok:
            raise ModelFileError(f'network model file {path} has inconsistent array shapes')
        return network


def fit_network(
    inputs,
    targets,
    output_names: tuple[str, ...],
    hidden_units: int = 24,
    l2_penalty: float = 1e-5,
    max_iterations: int = 2000,
    seed: int = 0,
    metadata: dict | None = None,
    output_weights=None,
) -> tuple[OneHiddenLayerNetwork, dict]:
    """Fit a one-hidden-layer network by L-BFGS (scipy.optimize.minimize) with analytic gradients.

    Loss = mean over samples and outputs of w_j times the squared standardised error of output
    j, + l2 * |W|^2. ``output_weights`` (O,) are the w_j, scaled to mean 1 (None: all 1, the
    plain mean). Weights matter where some outputs cannot be fitted well (the contact
    network's F_y and d_y, SPEC §6's null direction): their error dominates an equal-weight
    loss, and an output that is easy but wanted precisely (F_z) is left underfit.
    Returns the network and a report dict (initial and final loss, iterations).
    """
    x = np.asarray(inputs, dtype=float)
    y = np.asarray(targets, dtype=float)
    input_mean, input_scale = x.mean(axis=0), x.std(axis=0) + 1e-30
    output_mean, output_scale = y.mean(axis=0), y.std(axis=0) + 1e-30
    xn, yn = (x - input_mean) / input_scale, (y - output_mean) / output_scale
    n_in, n_out, n_samples = x.shape[1], y.shape[1], x.shape[0]
    if output_weights is None:
        weights = np.ones(n_out)
    else:
        weights = np.asarray(output_weights, dtype=float).reshape(-1)
        if weights.shape != (n_out,) or not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise ValueError(f'output_weights must be {n_out} finite values >= 0, got {weights}')
        if not np.any(weights > 0):
            raise ValueError('output_weights must not all be zero')
        weights = weights / weights.mean()
    rng = np.random.default_rng(seed)
    shapes = [(hidden_units, n_in), (hidden_units,), (n_out, hidden_units), (n_out,)]
    sizes = [int(np.prod(s)) for s in shapes]

    def unpack(p):
        parts, start = [], 0
        for shape, size in zip(shapes, sizes, strict=True):
            parts.append(p[start : start + size].reshape(shape))
            start += size
        return parts

    def loss_and_gradient(p):
        w1, b1, w2, b2 = unpack(p)
        hidden = np.tanh(xn @ w1.T + b1)
        error = hidden @ w2.T + b2 - yn
        weighted = weights * error
        scale = 2.0 / (n_samples * n_out)
        loss = np.sum(weighted * error) / (n_samples * n_out) + l2_penalty * (
            np.sum(w1**2) + np.sum(w2**2)
        )
        d_out = scale * weighted
        g_w2 = d_out.T @ hidden + 2.0 * l2_penalty * w2
        g_b2 = d_out.sum(axis=0)
        d_hidden = (d_out @ w2) * (1.0 - hidden * hidden)
        g_w1 = d_hidden.T @ xn + 2.0 * l2_penalty * w1
        g_b1 = d_hidden.sum(axis=0)
        return loss, np.concatenate([g.ravel() for g in (g_w1, g_b1, g_w2, g_b2)])

    start = np.concatenate(
        [
            rng.normal(0.0, 1.0 / np.sqrt(n_in), sizes[0]),
            np.zeros(sizes[1]),
            rng.normal(0.0, 1.0 / np.sqrt(hidden_units), sizes[2]),
            np.zeros(sizes[3]),
        ]
    )
    initial_loss = loss_and_gradient(start)[0]
    result = scipy.optimize.minimize(
        loss_and_gradient, start, jac=True, method='L-BFGS-B', options={'maxiter': max_iterations}
    )
    w1, b1, w2, b2 = unpack(result.x)
    network = OneHiddenLayerNetwork(
        w1,
        b1,
        w2,
        b2,
        input_mean,
        input_scale,
        output_mean,
        output_scale,
        tuple(output_names),
        dict(metadata or {}),
    )
    return network, {
        'initial_loss': float(initial_loss),
        'final_loss': float(result.fun),
        'iterations': int(result.nit),
        'message': str(result.message),
    }
