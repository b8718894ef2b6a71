"""Meta-learning (Sec 3.2.1, App A.1): robot features -> LF-PID parameters, for any robot.

The network follows Sec 3.2.1: the 10-D normalised features pass through two 256-unit layers
(LayerNorm, ReLU) and a 128-unit layer (ReLU); a sigmoid head gives theta in [0, 1]^D, which is
denormalised element-wise to the 330n-vector. Two heads:

- "dof" (the paper's): one linear layer per DOF count seen in training, 128 -> 330n. It cannot
  tune a robot whose DOF count no training robot had.
- "joint" (this book's default): one decoder shared by all joints, 128 + per-joint descriptors
  -> the 330 values of that joint (3 base gains, 3 scales, 12R consequents). It works for any n.

Targets are normalised per joint-block column (the 330 values of a joint), with bounds taken from
the training labels, so both heads learn in the same [0, 1] space and NMAE (mean absolute error
there, in %) compares them, over all 330 columns (the paper's definition) or over the columns that
vary (`dataset.varying_columns`). The dataset (features, descriptors, blocks, split) is `lfpid.dataset`.
"""
from __future__ import annotations

import copy
import io
import math
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .controller import Theta
from .dataset import GAINS_SCALES, JOINT_DESCRIPTORS, PER_JOINT, Sample, from_blocks, joint_descriptors, split
from .artifacts import write_bytes
from .errors import LfpidError
from .parallel import torch_threads
from .predictor import Normaliser, Predictor
from .robots import FEATURE_NAMES, Robot
from .timing import fastest_per_call

FORMAT = "lfpid-meta/1"


class MetaNet(nn.Module):
    """Encoder of Sec 3.2.1 with a per-DOF ("dof") or a per-joint ("joint") sigmoid head."""

    def __init__(self, head: str = "joint", dofs: tuple[int, ...] = (), n_desc: int = len(JOINT_DESCRIPTORS),
                 rank: int | None = None):
        super().__init__()
        if head not in ("joint", "dof"):
            raise ValueError(f"head must be 'joint' or 'dof', not {head!r}")
        if rank is not None and head != "joint":
            raise ValueError("low-rank consequents need the per-joint head")
        self.head, self.rank = head, rank
        self.encoder = nn.Sequential(
            nn.Linear(len(FEATURE_NAMES), 256), nn.LayerNorm(256), nn.ReLU(),
            nn.Linear(256, 256), nn.LayerNorm(256), nn.ReLU(),
            nn.Linear(256, 128), nn.ReLU())
        if head == "dof":
            self.heads = nn.ModuleDict({str(n): nn.Linear(128, PER_JOINT * n) for n in dofs})
        else:
            out = PER_JOINT if rank is None else GAINS_SCALES + rank
            self.decoder = nn.Sequential(nn.Linear(128 + n_desc, 128), nn.ReLU(), nn.Linear(128, out))
            if rank is not None:   # consequents = v U + u0: r coefficients per joint, a basis shared by all
                self.basis = nn.Linear(rank, PER_JOINT - GAINS_SCALES)

    def forward(self, features: torch.Tensor, joints: torch.Tensor) -> torch.Tensor:
        """features (B, 10), joints (B, n, 7) normalised -> blocks (B, n, 330) in [0, 1]."""
        h = self.encoder(features)
        b, n, _ = joints.shape
        if self.head == "dof":
            if str(n) not in self.heads:
                raise LfpidError(f"this model's per-DOF head has no output for {n} joints "
                                 f"(trained on {', '.join(sorted(self.heads))}); use a per-joint model")
            return torch.sigmoid(self.heads[str(n)](h)).view(b, n, PER_JOINT)
        z = self.decoder(torch.cat([h[:, None, :].expand(b, n, h.shape[1]), joints], dim=2))
        if self.rank is not None:
            z = torch.cat([z[..., :GAINS_SCALES], self.basis(z[..., GAINS_SCALES:])], dim=2)
        return torch.sigmoid(z)


def parameter_count(head: str, dofs: tuple[int, ...] = ()) -> int:
    """Trainable parameters of a `MetaNet` of `head` with output layers for `dofs`: the
    architecture's arithmetic, whatever it was trained on."""
    return sum(p.numel() for p in MetaNet(head, dofs).parameters() if p.requires_grad)


def weighted_mse(pred: torch.Tensor, target: torch.Tensor, weights: torch.Tensor,
                 columns: slice = slice(None)) -> torch.Tensor:
    """L_meta = (1/N) sum_v w_v ||theta*_v - theta_v||^2, per-element mean so that n does not weigh in;
    `columns` restricts it to some of each joint's 330 values (the [Kbar, s]-only ablation)."""
    per_sample = ((pred[..., columns] - target[..., columns]) ** 2).flatten(1).mean(1)
    return (weights * per_sample).mean()


@dataclass(frozen=True)
class TrainConfig:
    """App A.1: Adam lr 1e-3, weight decay 1e-5, batch 32, <= 500 epochs, patience 50, 20 % validation."""

    head: str = "joint"
    lr: float = 1e-3
    weight_decay: float = 1e-5
    batch: int = 32
    epochs: int = 500
    patience: int = 50
    val_fraction: float = 0.2
    seed: int = 0
    #: Ablations (App E.3): "gains_scales" learns [Kbar, s] only, the consequents are the training
    #: mean; `rank` predicts each joint's consequents as r coefficients on a learned basis.
    targets: str = "all"
    rank: int | None = None

    @property
    def columns(self) -> slice:
        return slice(0, GAINS_SCALES) if self.targets == "gains_scales" else slice(None)


@dataclass
class MetaModel:
    """A trained network with its normaliser: predicts theta for any robot (`predict`)."""

    net: MetaNet
    norm: Normaliser
    config: TrainConfig
    history: dict = field(default_factory=dict)
    _predictor: Predictor | None = field(default=None, repr=False)

    def predictor(self) -> Predictor:
        """The network as numpy arrays (`lfpid.predictor`): what predicting needs, without torch."""
        if self._predictor is None:
            weights = {k: (v.detach().numpy().T if v.ndim == 2 else v.detach().numpy()).copy()
                       for k, v in self.net.state_dict().items()}
            self._predictor = Predictor(weights, self.net.head, self.net.rank, self.config.targets, self.norm)
        return self._predictor

    def predict_blocks(self, features: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """Denormalised blocks (n, 330) for one robot, by the numpy forward pass."""
        return self.predictor().predict_blocks(features, joints)

    def predict(self, robot: Robot) -> Theta:
        """Zero-shot LF-PID parameters for `robot`."""
        return from_blocks(self.predict_blocks(robot.feature_vector(), joint_descriptors(robot)))

    def nmae(self, samples: list[Sample], norm: Normaliser | None = None, columns: np.ndarray | None = None) -> float:
        """Mean absolute error in the normalised [0, 1] target space, percent: per sample over its
        joints and the block `columns` (bool, (330,); None: all 330, the paper's definition), then
        over samples. Give `norm` (another model's) to compare models trained on different data on one scale."""
        norm = norm or self.norm
        cols = slice(None) if columns is None else np.asarray(columns, bool)
        if columns is not None and (cols.shape != (PER_JOINT,) or not cols.any()):
            raise ValueError(f"columns must be a bool mask of shape ({PER_JOINT},) with at least one True")
        errs = [np.abs(norm.encode(self.predict_blocks(s.features, s.joints)) - norm.encode(s.blocks))[:, cols].mean()
                for s in samples]
        return 100.0 * float(np.mean(errs))

    def latency_us(self, robot: Robot, calls: int = 200, blocks: int = 7) -> float:
        """Inference latency for `robot` in microseconds per prediction (features to blocks): the
        fastest of `blocks` timed blocks of `calls`, as `timeit` advises (`timing.fastest_per_call`)."""
        f, d = robot.feature_vector(), joint_descriptors(robot)
        return fastest_per_call(lambda: self.predict_blocks(f, d), calls, blocks) * 1e6

    @property
    def trainable_parameters(self) -> int:
        return sum(p.numel() for p in self.net.parameters() if p.requires_grad)

    def save(self, path: str | os.PathLike) -> None:
        """Write the model atomically (torch.save of tensors and plain values only)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        doc = {"format": FORMAT, "config": asdict(self.config), "state_dict": self.net.state_dict(),
               "dofs": sorted(int(k) for k in self.net.heads) if self.net.head == "dof" else [],
               "norm": {k: torch.as_tensor(v) for k, v in asdict(self.norm).items()},
               "history": self.history}
        buf = io.BytesIO()
        torch.save(doc, buf)
        write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike) -> MetaModel:
        """Read a model file; a missing, corrupt or incompatible file raises `LfpidError`."""
        try:
            doc = torch.load(path, map_location="cpu", weights_only=True)
        except FileNotFoundError:
            raise LfpidError(f"model file {path} does not exist") from None
        except Exception as exc:   # torch raises many types for a file that is not a model
            raise LfpidError(f"model file {path} is not a readable lfpid model: {type(exc).__name__}") from None
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise LfpidError(f"model file {path} is not an {FORMAT} model")
        try:
            config = TrainConfig(**doc["config"])
            net = MetaNet(config.head, tuple(doc["dofs"]), rank=config.rank)
            net.load_state_dict(doc["state_dict"])
            norm = Normaliser(**{k: v.numpy().astype(float) for k, v in doc["norm"].items()})
        except (KeyError, TypeError, RuntimeError, ValueError) as exc:
            raise LfpidError(f"model file {path} is incompatible with this lfpid: {exc}") from None
        net.eval()
        return cls(net, norm, config, doc.get("history", {}))


def _tensors(samples: list[Sample], norm: Normaliser) -> dict[int, tuple[torch.Tensor, ...]]:
    """Samples grouped by DOF count: (features, joints, targets, weights) tensors per n."""
    inv = np.array([1.0 / max(s.error, 1e-6) for s in samples])
    w = inv / inv.mean()                                       # w_v proportional to 1 / error, mean 1
    groups: dict[int, list[int]] = {}
    for i, s in enumerate(samples):
        groups.setdefault(s.n, []).append(i)
    out = {}
    for n, idx in groups.items():
        f, d = zip(*(norm.inputs(samples[i]) for i in idx))
        out[n] = (torch.tensor(np.stack(f), dtype=torch.float32), torch.tensor(np.stack(d), dtype=torch.float32),
                  torch.tensor(np.stack([norm.encode(samples[i].blocks) for i in idx]), dtype=torch.float32),
                  torch.tensor(w[idx], dtype=torch.float32))
    return out


def _loss(net: MetaNet, groups: dict, columns: slice = slice(None)) -> float:
    with torch.no_grad():
        total = sum(float(weighted_mse(net(f, d), t, w, columns)) * len(w) for f, d, t, w in groups.values())
    return total / sum(len(g[3]) for g in groups.values())


def train(samples: list[Sample], config: TrainConfig = TrainConfig(), val: list[Sample] | None = None,
          progress: bool = False) -> MetaModel:
    """Train on `samples`; validate on `val` (default: the random split of `config`).

    Early stopping: training stops `patience` epochs after the best validation loss, and the
    weights of that best epoch (a deep copy) are restored. Seeded: same data and config, same model.
    torch runs on one thread (`torch_threads`): the batches are tiny.

    Parameters
    ----------
    samples
        The labelled robots (`dataset.load_dataset`).
    config
        Head, optimiser, epochs, patience, split and seeds (App A.1's defaults).
    val
        Validation samples; None splits `samples` by `config`.

    Returns
    -------
    MetaModel
        The network with its normaliser; `history` holds the loss curves, the best epoch, the
        train / validation NMAE and ids, and the training seconds.
    """
    with torch_threads(1):
        return _train(samples, config, val)


def _train(samples: list[Sample], config: TrainConfig, val: list[Sample] | None) -> MetaModel:
    if val is None:
        samples, val = split(samples, config.val_fraction, config.seed)
    if not samples:
        raise LfpidError("no training samples left after the validation split")
    norm = Normaliser.fit(samples)
    dofs = tuple(sorted({s.n for s in samples}))
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)                          # weight init, without leaking global state
        net = MetaNet(config.head, dofs, rank=config.rank)
    gen = torch.Generator().manual_seed(config.seed)
    opt = torch.optim.Adam(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    train_groups, val_groups = _tensors(samples, norm), _tensors(val, norm) if val else {}
    best, best_state, best_epoch, wait = math.inf, copy.deepcopy(net.state_dict()), -1, 0
    hist = {"train_loss": [], "val_loss": [], "epochs": 0, "best_epoch": 0, "seconds": 0.0}
    t0 = time.perf_counter()
    for epoch in range(config.epochs):
        net.train()
        batches = []
        for n, group in train_groups.items():
            perm = torch.randperm(len(group[3]), generator=gen)
            batches += [(n, perm[i:i + config.batch]) for i in range(0, len(perm), config.batch)]
        for k in torch.randperm(len(batches), generator=gen).tolist():
            n, idx = batches[k]
            f, d, t, w = (x[idx] for x in train_groups[n])
            opt.zero_grad()
            loss = weighted_mse(net(f, d), t, w, config.columns)
            loss.backward()
            opt.step()
        net.eval()
        hist["train_loss"].append(_loss(net, train_groups, config.columns))
        score = _loss(net, val_groups, config.columns) if val_groups else hist["train_loss"][-1]
        hist["val_loss"].append(score)
        if score < best:
            best, best_state, best_epoch, wait = score, copy.deepcopy(net.state_dict()), epoch, 0
        else:
            wait += 1
            if wait >= config.patience:
                break
    net.load_state_dict(best_state)
    net.eval()
    hist.update(epochs=epoch + 1, best_epoch=best_epoch, seconds=time.perf_counter() - t0)
    model = MetaModel(net, norm, config, hist)
    model.history["train_nmae"] = model.nmae(samples)
    model.history["val_nmae"] = model.nmae(val) if val else float("nan")
    model.history["train_ids"] = [s.id for s in samples]
    model.history["val_ids"] = [s.id for s in val]
    return model


def nmae_by_robot(model: MetaModel, samples: list[Sample], columns: np.ndarray | None = None
                  ) -> dict[tuple[str, str], float]:
    """The model's NMAE (%) per base robot on its training and validation samples (Table E.1), over
    the block `columns` (see `MetaModel.nmae`): (robot, "train" | "val") -> NMAE, NaN where a split
    holds no sample of that robot."""
    by_id = {s.id: s for s in samples}
    out = {}
    for part in ("train", "val"):
        mine = [by_id[i] for i in model.history[f"{part}_ids"]]
        for r in sorted({s.base for s in samples}):
            sel = [s for s in mine if s.base == r]
            out[(r, part)] = model.nmae(sel, columns=columns) if sel else math.nan
    return out


def leave_one_platform_out(samples: list[Sample], config: TrainConfig) -> dict[str, MetaModel]:
    """Per base robot, a model trained without any of its variants (its own random split of the rest)."""
    return {r: train([s for s in samples if s.base != r], config) for r in sorted({s.base for s in samples})}


#: The ablations of Table 5 and App E.3 (`ablations`).
ABLATIONS = ("augmented (all variants)", "base robots only", "[Kbar, s] only", "low-rank consequents (rank 4)")


def ablations(samples: list[Sample], full: MetaModel, config: TrainConfig) -> dict[str, MetaModel]:
    """Table 5 and App E.3 on the validation robots of `full` (the augmented per-joint model):
    trained on the base robots alone (no augmentation), on [Kbar, s] only (consequents at the
    training mean), and with rank-4 consequents; all validated on the same robots."""
    val_ids = set(full.history["val_ids"])
    val = [s for s in samples if s.id in val_ids]
    rest = [s for s in samples if s.id not in val_ids]
    base = [s for s in rest if s.id.endswith("-base")] or rest[:1]
    return {ABLATIONS[0]: full,
            ABLATIONS[1]: train(base, replace(config, head="joint"), val=val),
            ABLATIONS[2]: train(rest, replace(config, head="joint", targets="gains_scales"), val=val),
            ABLATIONS[3]: train(rest, replace(config, head="joint", rank=4), val=val)}
