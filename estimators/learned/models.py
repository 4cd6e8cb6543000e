"""Torch models of the learned estimators: a band-RMS regressor, a profile-PSD regressor and a
track-class classifier (MLPs on the spectral features), their training loop and checkpoints.

Training: inputs and regression targets standardised with the training split's statistics;
Adam; mean-squared error (regression) or cross-entropy (class); a validation split; early
stopping on the validation loss with the best weights restored; ``torch.manual_seed``,
deterministic algorithms and one intra-op thread during training (the chunking of a
multi-threaded reduction can follow the machine's load, and these small MLPs gain nothing from
threads), so the same data and config give the same weights bit for bit on one machine.
Checkpoints are ``model.pt`` (the state dict) and ``config.json`` (the training config, the
dataset spec, the normalisation statistics): :func:`load` rebuilds the estimator.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from estimators.errors import EstimatorValueError
from estimators.learned.dataset import BANDS, Dataset, DatasetSpec
from estimators.learned.features import spectral_features

TARGETS = ("band_rms", "psd", "class")


@dataclass(frozen=True)
class TrainConfig:
    """Training settings (see the module docstring)."""

    target: str = "band_rms"
    hidden: tuple = (64, 64)
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4
    max_epochs: int = 400
    batch_size: int = 32
    patience: int = 30
    validation_fraction: float = 0.2
    seed: int = 0
    device: str = "cpu"

    def __post_init__(self) -> None:
        if self.target not in TARGETS:
            raise EstimatorValueError(f"TrainConfig.target={self.target!r}; one of {TARGETS}")
        if not 0 < self.validation_fraction < 1:
            raise EstimatorValueError("TrainConfig.validation_fraction must be in (0, 1)")
        for name in ("max_epochs", "batch_size", "patience"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise EstimatorValueError(f"TrainConfig.{name} must be an int >= 1")
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        check_device(self.device)


def check_device(device: str) -> str:
    """``device`` if torch can use it here ("cpu", or "cuda[:i]" with a visible GPU), else
    our error naming the devices this machine has."""
    available = ["cpu"] + [f"cuda:{i}" for i in range(torch.cuda.device_count())]
    try:
        parsed = torch.device(device)
    except (RuntimeError, TypeError):
        raise EstimatorValueError(
            f"device={device!r} is not a torch device; this machine has {available}") from None
    if parsed.type == "cuda" and not torch.cuda.is_available():
        raise EstimatorValueError(
            f"device={device!r}: no CUDA device is available here; use one of {available}")
    if parsed.type not in ("cpu", "cuda"):
        raise EstimatorValueError(f"device={device!r} is not supported; use one of {available}")
    return device


def _mlp(n_in: int, hidden: tuple, n_out: int) -> nn.Sequential:
    layers, width = [], n_in
    for h in hidden:
        layers += [nn.Linear(width, h), nn.GELU()]
        width = h
    layers.append(nn.Linear(width, n_out))
    return nn.Sequential(*layers)


def _targets(dataset: Dataset, target: str) -> np.ndarray:
    if target == "band_rms":
        return dataset.arrays["band_rms"]
    if target == "psd":
        return dataset.arrays["psd"]
    return dataset.arrays["class_index"].astype(np.int64)


@dataclass(eq=False)
class LearnedEstimator:
    """A trained model with its normalisation, ready to estimate from recordings.

    Attributes
    ----------
    model : torch.nn.Module
    config : TrainConfig
    spec : DatasetSpec
        The training data's spec (layout, feature grid, scenario distribution).
    x_mean, x_std, y_mean, y_std : ndarray
    rails, classes : tuple of str
    history : dict
        ``train_loss``, ``validation_loss`` per epoch, ``best_epoch``, ``seconds``.
    """

    model: nn.Module
    config: TrainConfig
    spec: DatasetSpec
    x_mean: np.ndarray
    x_std: np.ndarray
    y_mean: np.ndarray
    y_std: np.ndarray
    rails: tuple
    classes: tuple
    history: dict = field(default_factory=dict)

    def predict_features(self, features: np.ndarray) -> np.ndarray:
        """Raw predictions for feature rows (n, n_features): log10 values for the regressors
        (band RMS [m] or PSD [m²/(cycle/m)]), class indices for the classifier."""
        x = (np.atleast_2d(features) - self.x_mean) / self.x_std
        self.model.eval()
        with torch.no_grad():
            out = self.model(torch.as_tensor(x, dtype=torch.float32,
                                             device=self.config.device)).cpu().numpy()
        if self.config.target == "class":
            return out.argmax(axis=1)
        return out * self.y_std + self.y_mean

    def _features(self, recording) -> np.ndarray:
        names = recording.channel_names
        missing = [s for s in self.spec.sites if s not in names]
        if missing:
            raise EstimatorValueError(
                f"the model was trained on sites {self.spec.sites}; the recording lacks "
                f"{missing}")
        data = recording.data[:, [names.index(s) for s in self.spec.sites]]
        return spectral_features(data, recording.fs_hz, float(np.mean(recording.speed_mps)),
                                 np.array(self.spec.n_grid))

    def band_rms(self, recording) -> dict:
        """{(rail, band): RMS [m]} from a recording (band-RMS models)."""
        if self.config.target != "band_rms":
            raise EstimatorValueError(f"this model predicts {self.config.target!r}")
        values = 10 ** self.predict_features(self._features(recording))[0]
        keys = [(rail, band) for rail in self.rails for band in BANDS]
        return dict(zip(keys, values, strict=True))

    def profile_psd(self, recording):
        """The profile PSD as a :class:`~estimators.track.gonzalez.ProfilePSDEstimate`
        (PSD models), the interface of the physics-based PSD estimators."""
        from estimators.track.estimates import ProfilePSDEstimate

        if self.config.target != "psd":
            raise EstimatorValueError(f"this model predicts {self.config.target!r}")
        speed = float(np.mean(recording.speed_mps))
        n = np.array(self.spec.n_grid)
        g = 10 ** self.predict_features(self._features(recording))[0]
        return ProfilePSDEstimate(n * speed, g / speed, speed)

    def track_class(self, recording) -> str:
        if self.config.target != "class":
            raise EstimatorValueError(f"this model predicts {self.config.target!r}")
        return self.classes[int(self.predict_features(self._features(recording))[0])]

    def save(self, folder: Path) -> Path:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        torch.save(self.model.state_dict(), folder / "model.pt")
        config = {"train": asdict(self.config), "spec": self.spec.to_json(),
                  "n_features": int(self.x_mean.size), "n_outputs": int(self._n_outputs()),
                  "x_mean": self.x_mean.tolist(), "x_std": self.x_std.tolist(),
                  "y_mean": self.y_mean.tolist(), "y_std": self.y_std.tolist(),
                  "rails": list(self.rails), "classes": list(self.classes),
                  "history": {k: v for k, v in self.history.items()}}
        (folder / "config.json").write_text(json.dumps(config, indent=1, default=str),
                                            encoding="utf-8")
        return folder

    def _n_outputs(self) -> int:
        return int(self.model[-1].out_features)


def load(folder: Path) -> LearnedEstimator:
    """Rebuild an estimator saved by :meth:`LearnedEstimator.save`."""
    folder = Path(folder)
    config_path, weights_path = folder / "config.json", folder / "model.pt"
    if not config_path.exists():
        raise EstimatorValueError(f"{folder} has no config.json: not a saved estimator")
    try:
        config = json.loads(config_path.read_text(encoding="utf-8"))
        train = TrainConfig(**{**config["train"], "hidden": tuple(config["train"]["hidden"])})
        spec = DatasetSpec.from_json(config["spec"])
        stats = {k: np.asarray(config[k], dtype=float)
                 for k in ("x_mean", "x_std", "y_mean", "y_std")}
        n_features, n_outputs = int(config["n_features"]), int(config["n_outputs"])
        rails, classes = tuple(config["rails"]), tuple(config["classes"])
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError) as error:
        if isinstance(error, EstimatorValueError):
            raise
        raise EstimatorValueError(f"{config_path}: damaged estimator config "
                                  f"({type(error).__name__}: {error})") from None
    for name, values in stats.items():
        if not np.all(np.isfinite(values)):
            raise EstimatorValueError(f"{config_path}: {name} is not finite")
    for name in ("x_std", "y_std"):
        if np.any(stats[name] <= 0):
            raise EstimatorValueError(
                f"{config_path}: {name} has zero or negative entries: a standardisation "
                "without variance cannot be inverted (retrain with more varied data)")
    if stats["x_mean"].size != n_features or stats["x_std"].size != n_features:
        raise EstimatorValueError(
            f"{config_path}: x_mean/x_std have {stats['x_mean'].size}/{stats['x_std'].size} "
            f"entries for n_features={n_features}")
    if not weights_path.exists():
        raise EstimatorValueError(f"{folder} has no model.pt: not a saved estimator")
    model = _mlp(n_features, train.hidden, n_outputs).to(train.device)
    try:
        state = torch.load(weights_path, map_location=train.device, weights_only=True)
        model.load_state_dict(state)
    except Exception as error:  # torch raises RuntimeError, EOFError, UnpicklingError, ...
        raise EstimatorValueError(f"{weights_path}: damaged or mismatched weights "
                                  f"({type(error).__name__}: "
                                  f"{str(error).splitlines()[0] if str(error) else ''})"
                                  ) from None
    return LearnedEstimator(model, train, spec, stats["x_mean"], stats["x_std"],
                            stats["y_mean"], stats["y_std"], rails, classes,
                            config.get("history", {}))


def train(dataset: Dataset, config: TrainConfig | None = None, *,
          progress=None) -> LearnedEstimator:
    """Train a model on ``dataset`` (``progress``: optional callable(epoch, train, val))."""
    config = config or TrainConfig()
    n = len(dataset)
    if n < 5:
        raise EstimatorValueError(f"the dataset has {n} samples; need at least 5 to train")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _train(dataset, config, progress)
    finally:
        torch.set_num_threads(threads)


def _train(dataset: Dataset, config: TrainConfig, progress) -> LearnedEstimator:
    n = len(dataset)
    torch.manual_seed(config.seed)
    torch.use_deterministic_algorithms(True)
    rng = np.random.default_rng(config.seed)
    order = rng.permutation(n)
    n_val = max(1, round(config.validation_fraction * n))
    val_idx, train_idx = order[:n_val], order[n_val:]
    x = dataset.arrays["features"].astype(float)
    y = _targets(dataset, config.target)
    x_mean, x_std = x[train_idx].mean(axis=0), x[train_idx].std(axis=0) + 1e-8
    if config.target == "class":
        y_mean, y_std = np.zeros(1), np.ones(1)
        n_out = len(dataset.classes)
        loss_fn = nn.CrossEntropyLoss()
    else:
        y_mean, y_std = y[train_idx].mean(axis=0), y[train_idx].std(axis=0) + 1e-8
        n_out = y.shape[1]
        loss_fn = nn.MSELoss()
    device = torch.device(config.device)

    def tensors(idx):
        xt = torch.as_tensor((x[idx] - x_mean) / x_std, dtype=torch.float32, device=device)
        if config.target == "class":
            return xt, torch.as_tensor(y[idx], dtype=torch.int64, device=device)
        return xt, torch.as_tensor((y[idx] - y_mean) / y_std, dtype=torch.float32,
                                   device=device)

    x_train, y_train = tensors(train_idx)
    x_val, y_val = tensors(val_idx)
    model = _mlp(x.shape[1], config.hidden, n_out).to(device)
    optimiser = torch.optim.Adam(model.parameters(), lr=config.learning_rate,
                                 weight_decay=config.weight_decay)
    generator = torch.Generator().manual_seed(config.seed)
    best, best_loss, best_epoch, waited = None, np.inf, 0, 0
    history: dict = {"train_loss": [], "validation_loss": []}
    start = time.perf_counter()
    for epoch in range(config.max_epochs):
        model.train()
        perm = torch.randperm(x_train.shape[0], generator=generator)
        total = 0.0
        for i in range(0, x_train.shape[0], config.batch_size):
            batch = perm[i:i + config.batch_size]
            optimiser.zero_grad()
            loss = loss_fn(model(x_train[batch]), y_train[batch])
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * batch.numel()
        model.eval()
        with torch.no_grad():
            val = float(loss_fn(model(x_val), y_val))
        history["train_loss"].append(total / x_train.shape[0])
        history["validation_loss"].append(val)
        if progress:
            progress(epoch, history["train_loss"][-1], val)
        if val < best_loss - 1e-9:
            best, best_loss, best_epoch, waited = \
                {k: v.detach().clone() for k, v in model.state_dict().items()}, val, epoch, 0
        else:
            waited += 1
            if waited >= config.patience:
                break
    model.load_state_dict(best)
    history.update({"best_epoch": best_epoch, "best_validation_loss": best_loss,
                    "seconds": time.perf_counter() - start, "n_train": int(train_idx.size),
                    "n_validation": int(val_idx.size)})
    return LearnedEstimator(model, config, dataset.spec, x_mean, x_std, y_mean, y_std,
                            dataset.rails, dataset.classes, history)
