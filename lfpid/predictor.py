"""The meta-network's forward pass in numpy, and the portable model file `lfpid tune` reads.

A trained `meta.MetaModel` holds a torch network; predicting needs none of torch. `Predictor`
holds the same weights as float32 arrays (linear maps stored (in, out)) with the `Normaliser`,
and runs the network of Sec 3.2.1 as a dozen array operations: torch's per-operator dispatch
alone would cost more than the 0.1 ms latency budget, and importing torch costs seconds on
every `lfpid tune`. `Predictor.save` writes an npz that numpy alone reads (no pickle), which is
the file shipped as package data (`lfpid.shipped`).
"""
from __future__ import annotations

import hashlib
import io
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .artifacts import write_bytes
from .controller import Theta
from .dataset import PER_JOINT, from_blocks, joint_descriptors
from .errors import LfpidError
from .robots import Robot

FORMAT = "lfpid-predictor/1"


@dataclass
class Normaliser:
    """Feature/descriptor z-scores and per-column target bounds, fitted on the training samples."""

    f_mean: np.ndarray
    f_std: np.ndarray
    d_mean: np.ndarray
    d_std: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    mean: np.ndarray     #: per-column mean of the training targets (normalised)

    @classmethod
    def fit(cls, samples: list, margin: float = 0.1) -> Normaliser:
        f = np.stack([s.features for s in samples])
        d = np.concatenate([s.joints for s in samples])
        t = np.concatenate([s.blocks for s in samples])
        lo, hi = t.min(0), t.max(0)
        width = np.maximum(hi - lo, 1e-3)
        lo, hi = lo - margin * width, hi + margin * width
        return cls(f.mean(0), np.where(f.std(0) > 0, f.std(0), 1.0), d.mean(0), np.where(d.std(0) > 0, d.std(0), 1.0),
                   lo, hi, ((t - lo) / (hi - lo)).mean(0))

    def inputs(self, s) -> tuple[np.ndarray, np.ndarray]:
        return (s.features - self.f_mean) / self.f_std, (s.joints - self.d_mean) / self.d_std

    def encode(self, blocks: np.ndarray) -> np.ndarray:
        return (blocks - self.lo) / (self.hi - self.lo)

    def decode(self, unit: np.ndarray) -> np.ndarray:
        return self.lo + unit * (self.hi - self.lo)


@dataclass(frozen=True)
class Predictor:
    """A trained meta-network as arrays: `predict(robot)` gives its zero-shot theta.

    :param weights: the state dict as float32 arrays, linear maps (in, out)
    :param head: "joint" or "dof" (`meta.MetaNet`)
    :param rank: the low-rank consequents' rank, or None
    :param targets: "all", or "gains_scales" (consequents at the training mean)
    :param norm: the training set's normaliser
    """

    weights: dict
    head: str
    rank: int | None
    targets: str
    norm: Normaliser

    def predict_blocks(self, features: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """Denormalised blocks (n, 330) for one robot."""
        f = ((features - self.norm.f_mean) / self.norm.f_std).astype(np.float32)
        d = ((joints - self.norm.d_mean) / self.norm.d_std).astype(np.float32)
        unit = self.forward(f, d).astype(np.float64)
        if self.targets == "gains_scales":
            unit[:, 6:] = self.norm.mean[6:]
        return self.norm.decode(unit)

    def forward(self, f: np.ndarray, d: np.ndarray) -> np.ndarray:
        """The network on normalised features f (10,) and descriptors d (n, 7): blocks in [0, 1]."""
        w = self.weights

        def linear(x, k):
            return x @ w[f"{k}.weight"] + w[f"{k}.bias"]

        def layer_norm(x, k):           # x is one feature vector here
            xc = x - x.sum() / x.size
            return xc * (w[f"{k}.weight"] / np.sqrt(xc @ xc / x.size + 1e-5)) + w[f"{k}.bias"]

        h = np.maximum(layer_norm(linear(f, "encoder.0"), "encoder.1"), 0)
        h = np.maximum(layer_norm(linear(h, "encoder.3"), "encoder.4"), 0)
        h = np.maximum(linear(h, "encoder.6"), 0)
        n = d.shape[0]
        if self.head == "dof":
            if f"heads.{n}.weight" not in w:
                seen = sorted(int(k.split(".")[1]) for k in w if k.startswith("heads.") and k.endswith(".weight"))
                raise LfpidError(f"this model's per-DOF head has no output for {n} joints "
                                 f"(trained on {', '.join(map(str, seen))}); use a per-joint model")
            z = linear(h, f"heads.{n}").reshape(n, PER_JOINT)
        else:
            # decoder.0 on [h, d_j]: the robot's half is the same for every joint, so apply it once
            wd = w["decoder.0.weight"]
            z = np.maximum(h @ wd[:h.size] + w["decoder.0.bias"] + d @ wd[h.size:], 0)
            z = linear(z, "decoder.2")
            if self.rank is not None:
                z = np.concatenate([z[:, :6], linear(z[:, 6:], "basis")], axis=1)
        return 1.0 / (1.0 + np.exp(-z))

    def predict(self, robot: Robot) -> Theta:
        """Zero-shot LF-PID parameters for `robot`."""
        return from_blocks(self.predict_blocks(robot.feature_vector(), joint_descriptors(robot)))

    def save(self, path: str | os.PathLike) -> None:
        """Write the npz atomically: arrays only, the configuration as JSON text in it."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = json.dumps({"format": FORMAT, "head": self.head, "rank": self.rank, "targets": self.targets})
        buf = io.BytesIO()
        np.savez(buf, __meta__=np.array(meta), **{f"w/{k}": v for k, v in self.weights.items()},
                 **{f"norm/{k}": v for k, v in asdict(self.norm).items()})
        write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike) -> Predictor:
        """Read a file `save` wrote; a missing, corrupt or foreign file raises `LfpidError`."""
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["__meta__"]))
                if meta.get("format") != FORMAT:
                    raise LfpidError(f"model file {path} is not an {FORMAT} model")
                weights = {k[2:]: z[k] for k in z.files if k.startswith("w/")}
                norm = Normaliser(**{k[5:]: z[k].astype(float) for k in z.files if k.startswith("norm/")})
            return cls(weights, meta["head"], meta["rank"], meta["targets"], norm)
        except FileNotFoundError:
            raise LfpidError(f"model file {path} does not exist") from None
        except LfpidError:
            raise
        except Exception as exc:   # zipfile, json and numpy raise many types for a foreign file
            raise LfpidError(f"model file {path} is not a readable lfpid model: {type(exc).__name__}") from None


def sha256(path: str | os.PathLike) -> str:
    """The sha256 of a file's bytes, hex."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
