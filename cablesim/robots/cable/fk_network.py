"""Neural-network forward kinematics (paper 000 section 6, its ref. [24]): an MLP maps the m
cable lengths to the pose.

Trained offline on an inverse-kinematics dataset the package makes itself: poses drawn
uniformly from the task's workspace box (:func:`training_box`), their lengths by
:func:`cable_lengths_batch`. The network is scikit-learn's ``MLPRegressor`` (tanh, L-BFGS) on
standardized lengths; it learns the residual of a cubic least-squares fit of the pose (every
monomial of the m standardized lengths up to degree 3: 84 terms for six cables, 165 for eight),
which takes the bulk of the map (to about 3 mm) and leaves the network its finer curvature. The
trained weights are cached as plain arrays (``.npz``, no pickle) keyed by the compiled model's
hash and the training settings, and evaluated here with numpy (a few m x 64 products:
microseconds, against sklearn's ~0.1 ms per call of input checks).
"""

from __future__ import annotations

import itertools
import sys
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import cache

import mujoco
import numpy as np

from cablesim.cache import cache_key, cache_path, discard, load_arrays, model_hash, save_arrays
from cablesim.errors import SettingsError
from cablesim.robots.cable.dynamics import CableRobotParameters
from cablesim.robots.cable.kinematics import cable_lengths_batch
from cablesim.robots.cable.reference import initial_pose, make_reference

FORMAT_VERSION = 2  # bump when the training or the stored arrays change
CHUNK_ITERATIONS = 50  # L-BFGS iterations between two progress reports
HELD_OUT = 2000
FIT_DEGREE = 3


@cache
def monomial_terms(m: int) -> np.ndarray:
    """Monomials of m inputs as index triples into [1, x_0 .. x_{m-1}]: (0, 0, 0) is 1,
    (0, 0, i + 1) is x_i, ... (3, k) for k = C(m + 3, 3) terms."""
    return np.array(
        [(0, 0, 0)]
        + [
            (0,) * (3 - d) + tuple(i + 1 for i in c)
            for d in range(1, FIT_DEGREE + 1)
            for c in itertools.combinations_with_replacement(range(m), d)
        ]
    ).T


def monomials(x: np.ndarray) -> np.ndarray:
    """(n, m) -> (n, k): 1 and every product of up to three of the m inputs."""
    terms = monomial_terms(x.shape[1])
    ext = np.hstack([np.ones((x.shape[0], 1)), x])
    return ext[:, terms[0]] * ext[:, terms[1]] * ext[:, terms[2]]


@dataclass(frozen=True)
class FkTraining:
    """What shapes a trained network (part of its cache key)."""

    samples: int
    layers: tuple[int, ...]
    seed: int
    iterations: int
    box_low: tuple[float, ...]
    box_high: tuple[float, ...]


def training_box(task, model) -> tuple[np.ndarray, np.ndarray]:
    """The task's workspace on the robot ``model``: the reference's poses over ``task.fk_span``
    seconds and the initial pose, widened by ``task.fk_margin`` (m) and ``task.fk_angle_margin``
    (rad)."""
    poses, _, _ = make_reference(task, model).sample(np.linspace(0.0, task.fk_span, 2001))
    poses = np.vstack([poses, initial_pose(task, model)[None]])
    margin = np.array([task.fk_margin] * 3 + [task.fk_angle_margin] * 3)
    return poses.min(axis=0) - margin, poses.max(axis=0) + margin


def training_settings(task, model) -> FkTraining:
    low, high = training_box(task, model)
    return FkTraining(
        task.fk_samples,
        tuple(task.fk_layers),
        task.fk_seed,
        task.fk_iterations,
        tuple(np.round(low, 9).tolist()),
        tuple(np.round(high, 9).tolist()),
    )


def sample_poses(training: FkTraining, n: int, rng: np.random.Generator) -> np.ndarray:
    low, high = np.array(training.box_low), np.array(training.box_high)
    return low + (high - low) * rng.random((n, 6))


class NetworkFk:
    """The trained network: lengths -> pose, evaluated with numpy."""

    def __init__(self, arrays: dict[str, np.ndarray]):
        self.arrays = arrays
        self.length_mean = arrays["length_mean"]
        self.length_std = arrays["length_std"]
        self.fit = arrays["fit"]  # (k, 6): monomials of the standardized lengths -> pose
        self.residual_std = arrays["residual_std"]
        n_layers = int(arrays["n_layers"])
        self.weights = [arrays[f"w{i}"] for i in range(n_layers)]
        self.biases = [arrays[f"b{i}"] for i in range(n_layers)]
        self.length_low = arrays["length_low"]
        self.length_high = arrays["length_high"]
        self._ext = np.ones(len(self.length_mean) + 1)
        self._terms = monomial_terms(len(self.length_mean))
        self._hidden = list(zip(self.weights[:-1], self.biases[:-1], strict=True))
        self._out_w = self.weights[-1] * self.residual_std  # the output layer, rescaled once
        self._out_b = self.biases[-1] * self.residual_std

    def predict(self, lengths: np.ndarray) -> np.ndarray:
        """Poses (n, 6) of lengths (n, m), or one pose of one set of m lengths."""
        lengths = np.asarray(lengths, dtype=float)
        if lengths.ndim == 1:
            return self.predict_one(lengths)
        x = (lengths - self.length_mean) / self.length_std
        h = x
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = np.tanh(h @ w + b)
        return monomials(x) @ self.fit + (h @ self.weights[-1] + self.biases[-1]) * self.residual_std

    def predict_one(self, lengths: np.ndarray) -> np.ndarray:
        """:meth:`predict` of one set of lengths, with as few numpy calls as it takes (every tick)."""
        ext = self._ext
        ext[1:] = lengths
        ext[1:] -= self.length_mean
        ext[1:] /= self.length_std
        x = ext[1:]
        h = x
        for w, b in self._hidden:
            h = np.tanh(h @ w + b)
        t0, t1, t2 = self._terms
        terms = ext[t0] * ext[t1] * ext[t2]
        return terms @ self.fit + h @ self._out_w + self._out_b

    def inside(self, lengths: np.ndarray) -> bool:
        """Lengths within the range seen in training (beyond it the network extrapolates)."""
        return bool(np.all(lengths >= self.length_low) and np.all(lengths <= self.length_high))


def train(
    params: CableRobotParameters,
    training: FkTraining,
    progress: Callable[[int, int, float], None] | None = None,
) -> tuple[NetworkFk, dict]:
    """Fit the network on ``training.samples`` poses; report (done, total, loss) as it goes.
    Returns the network and its accuracy on :data:`HELD_OUT` held-out poses."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor

    if training.samples < 50:
        raise SettingsError(f"FK training needs at least 50 samples, got {training.samples}")
    if not training.layers or min(training.layers) < 1:
        raise SettingsError(f"FK network layers must be positive sizes, got {training.layers}")
    rng = np.random.default_rng(training.seed)
    poses = sample_poses(training, training.samples, rng)
    lengths = cable_lengths_batch(params, poses)
    mean, std = lengths.mean(axis=0), lengths.std(axis=0)
    x = (lengths - mean) / std
    design = monomials(x)
    fit, *_ = np.linalg.lstsq(design, poses, rcond=None)
    residual = poses - design @ fit
    residual_std = residual.std(axis=0)
    net = MLPRegressor(
        hidden_layer_sizes=training.layers,
        activation="tanh",
        solver="lbfgs",
        max_iter=CHUNK_ITERATIONS,
        tol=0.0,
        warm_start=True,
        random_state=training.seed,
    )
    done = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        while done < training.iterations:
            net.max_iter = min(CHUNK_ITERATIONS, training.iterations - done)
            net.fit(x, residual / residual_std)
            done += net.max_iter
            if progress is not None:
                progress(done, training.iterations, float(net.loss_))
    arrays = {
        "format": np.array(FORMAT_VERSION),
        "length_mean": mean,
        "length_std": std,
        "fit": fit,
        "residual_std": residual_std,
        "n_layers": np.array(len(net.coefs_)),
        "length_low": lengths.min(axis=0),
        "length_high": lengths.max(axis=0),
    }
    for i, (w, b) in enumerate(zip(net.coefs_, net.intercepts_, strict=True)):
        arrays[f"w{i}"], arrays[f"b{i}"] = w, b
    network = NetworkFk(arrays)
    return network, accuracy(network, params, training)


def accuracy(network: NetworkFk, params: CableRobotParameters, training: FkTraining) -> dict:
    """Position and orientation RMS and max error on :data:`HELD_OUT` poses the training never
    saw (drawn from another seed's stream)."""
    rng = np.random.default_rng([training.seed, 1])
    poses = sample_poses(training, HELD_OUT, rng)
    error = network.predict(cable_lengths_batch(params, poses)) - poses
    position = np.linalg.norm(error[:, :3], axis=1)
    angle = np.linalg.norm(error[:, 3:], axis=1)
    return {
        "held_out_poses": HELD_OUT,
        "position_rms_m": float(np.sqrt(np.mean(position**2))),
        "position_max_m": float(position.max()),
        "orientation_rms_rad": float(np.sqrt(np.mean(angle**2))),
        "orientation_max_rad": float(angle.max()),
    }


def cache_file(model: mujoco.MjModel, training: FkTraining):
    key = cache_key("fk-network", FORMAT_VERSION, CHUNK_ITERATIONS, model_hash(model), asdict(training))
    return cache_path("fk-network", key, ".npz")


def load_or_train(
    model: mujoco.MjModel,
    task,
    announce: Callable[[str], None] = lambda m: print(m, file=sys.stderr),
    progress: Callable[[int, int, float], None] | None = None,
    retrain: bool = False,
) -> tuple[NetworkFk, bool, dict]:
    """The cached network of this model and task, training it once when missing.
    Returns (network, cache_hit, accuracy)."""
    params = CableRobotParameters.from_model(model)
    training = training_settings(task, model)
    path = cache_file(model, training)
    arrays = None if retrain else load_arrays(path, ("format", "n_layers"))
    if arrays is not None and int(arrays["format"]) == FORMAT_VERSION:
        try:
            network = NetworkFk(arrays)
        except KeyError as exc:
            discard(path, f"no array {exc}")
        else:
            return network, True, accuracy(network, params, training)
    announce(
        f"cablesim: training the FK network once ({training.samples} poses, layers "
        f"{','.join(map(str, training.layers))}); cached in {path}"
    )
    network, acc = train(params, training, progress)
    save_arrays(path, network.arrays)
    return network, False, acc
