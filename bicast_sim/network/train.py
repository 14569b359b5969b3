"""Training of the authority network (``bicast train``).

    bicast train --data data/authority --config small --out runs/small            # 60 epochs
    bicast train --data data/authority --config small --out runs/small --resume   # continue
    bicast train --data data/authority --config paper --out runs/paper            # GPU-sized

AdamW (lr 1e-4, batch 32, 60 epochs by default) on the loss of ``loss.authority_loss``; after each
epoch the validation split is scored, ``OUT/last.pt`` (weights + optimiser + history, for
``--resume``) and ``OUT/best.pt`` (lowest validation loss, weights only) are written atomically, and
the curves go to ``OUT/log.csv`` and ``OUT/log.json``. The FSR and safety streams are standardised
with the training split's statistics, stored in the weights.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from bicast_sim.network.checkpoint import (
    CheckpointError,
    load_checkpoint,
    read_checkpoint,
    save_checkpoint,
)
from bicast_sim.network.config import NetworkConfig, TrainConfig
from bicast_sim.network.data import Windows
from bicast_sim.network.loss import authority_loss
from bicast_sim.network.model import AuthorityNet

log = logging.getLogger(__name__)
LOG_FIELDS = (
    "epoch",
    "train_loss",
    "train_huber_L",
    "train_huber_R",
    "val_loss",
    "val_huber_L",
    "val_huber_R",
    "val_mae_L",
    "val_mae_R",
    "lr",
    "seconds",
)


def batches(n: int, batch_size: int, generator: torch.Generator | None):
    order = torch.randperm(n, generator=generator) if generator is not None else torch.arange(n)
    for start in range(0, n, batch_size):
        yield order[start : start + batch_size]


def random_shift(
    frames: torch.Tensor, max_px: int, generator: torch.Generator | None
) -> torch.Tensor:
    """(B, f, 3, S, S): each window shifted by its own random (dx, dy) ∈ [−max_px, max_px]² pixels,
    the same for its f frames, edges replicated."""
    if max_px <= 0:
        return frames
    b, f, c, h, w = frames.shape
    padded = torch.nn.functional.pad(
        frames.reshape(b, f * c, h, w), (max_px,) * 4, mode="replicate"
    )
    offsets = torch.randint(0, 2 * max_px + 1, (b, 2), generator=generator)
    out = torch.stack(
        [padded[i, :, dy : dy + h, dx : dx + w] for i, (dx, dy) in enumerate(offsets.tolist())]
    )
    return out.reshape(b, f, c, h, w)


def _loss(model, data: Windows, idx, tc: TrainConfig, generator: torch.Generator | None = None):
    frames = data.float_frames(idx)
    if generator is not None:  # training: augmentation (evaluation passes no generator)
        frames = random_shift(frames, tc.augment_shift_px, generator)
    pred = model(frames, data.fsr[idx], data.safety[idx])
    return pred, authority_loss(
        pred,
        data.alpha[idx],
        data.valid[idx],
        model,
        w_left=tc.w_left,
        w_right=tc.w_right,
        lambda_s=tc.lambda_s,
        lambda_1=tc.lambda_1,
        huber_delta=tc.huber_delta,
        l1_reduction=tc.l1_reduction,
    )


@torch.no_grad()
def score(model: AuthorityNet, data: Windows, tc: TrainConfig) -> dict:
    """Mean loss terms and the MAE of the current-step prediction (chunk position 0) per arm."""
    model.eval()
    total, huber, abs_err, count = 0.0, torch.zeros(2), torch.zeros(2), 0
    for idx in batches(len(data), 64, None):
        pred, terms = _loss(model, data, idx, tc)
        n = len(idx)
        total += float(terms.total) * n
        huber += terms.huber * n
        abs_err += (pred[:, :, 0] - data.alpha[idx][:, 0, :]).abs().sum(0)
        count += n
    return {
        "loss": total / count,
        "huber": (huber / count).tolist(),
        "mae": (abs_err / count).tolist(),
    }


def train(
    config: NetworkConfig,
    tc: TrainConfig,
    train_data: Windows,
    val_data: Windows,
    out: str | Path,
    resume: bool = False,
    progress: Callable[[dict], None] | None = None,
    meta: dict | None = None,
) -> dict:
    """Train into ``out``; returns {"best": path, "last": path, "history": [...], "best_val_loss": x}."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    last, best = out / "last.pt", out / "best.pt"
    torch.set_num_threads(tc.threads)
    train_data, val_data = train_data.with_chunk(config.chunk), val_data.with_chunk(config.chunk)
    torch.manual_seed(tc.seed)
    model = AuthorityNet(config)
    optimiser = torch.optim.AdamW(model.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
    history: list[dict] = []
    start_epoch = 0
    best_val = math.inf
    if last.exists():
        if not resume:
            raise ValueError(
                f"{out} already holds a training run ({last}); pass --resume to continue it or use another --out"
            )
        payload = read_checkpoint(last)
        state = payload.get("train")
        if not isinstance(state, dict):
            raise CheckpointError(f"{last} has no training state to resume from")
        saved_tc = TrainConfig.from_dict(state["train_config"])
        if {**saved_tc.to_dict(), "epochs": 0} != {**tc.to_dict(), "epochs": 0}:
            raise ValueError(
                f"{last} was trained with other settings ({saved_tc}); resume with the same ones (only --epochs may change)"
            )
        model, _ = load_checkpoint(last, expect=config)
        optimiser = torch.optim.AdamW(model.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
        optimiser.load_state_dict(state["optimizer"])
        history = json.loads(state["history"])
        start_epoch = int(state["epoch"])
        best_val = float(state["best_val_loss"])
        log.info("resuming %s at epoch %d", out, start_epoch)
    else:
        model.set_normalisation(train_data.fsr, train_data.safety)
    generator = torch.Generator()
    for epoch in range(start_epoch, tc.epochs):
        generator.manual_seed(tc.seed * 100003 + epoch)  # the same order whether resumed or not
        model.train()
        t0 = time.perf_counter()
        total, huber, n_seen = 0.0, torch.zeros(2), 0
        for idx in batches(len(train_data), tc.batch_size, generator):
            _, terms = _loss(model, train_data, idx, tc, generator)
            optimiser.zero_grad(set_to_none=True)
            terms.total.backward()
            optimiser.step()
            total += float(terms.total.detach()) * len(idx)
            huber += terms.huber * len(idx)
            n_seen += len(idx)
        val = score(model, val_data, tc)
        row = {
            "epoch": epoch + 1,
            "train_loss": total / n_seen,
            "train_huber_L": float(huber[0] / n_seen),
            "train_huber_R": float(huber[1] / n_seen),
            "val_loss": val["loss"],
            "val_huber_L": val["huber"][0],
            "val_huber_R": val["huber"][1],
            "val_mae_L": val["mae"][0],
            "val_mae_R": val["mae"][1],
            "lr": tc.lr,
            "seconds": time.perf_counter() - t0,
        }
        history.append(row)
        run_meta = {
            **(meta or {}),
            "epochs_done": epoch + 1,
            "train_config": json.dumps(tc.to_dict()),
            "train_items": len(train_data),
            "val_items": len(val_data),
        }
        if val["loss"] < best_val:
            best_val = val["loss"]
            save_checkpoint(
                best, model, meta={**run_meta, "val_loss": best_val, "best_epoch": epoch + 1}
            )
        state = {
            "optimizer": optimiser.state_dict(),
            "epoch": epoch + 1,
            "history": json.dumps(history),
            "best_val_loss": best_val,
            "train_config": tc.to_dict(),
        }
        save_checkpoint(last, model, meta=run_meta, train_state=state)
        _write_logs(out, history)
        log.info(
            "epoch %d/%d train %.4f val %.4f (MAE L %.3f R %.3f) %.1f s",
            epoch + 1,
            tc.epochs,
            row["train_loss"],
            row["val_loss"],
            row["val_mae_L"],
            row["val_mae_R"],
            row["seconds"],
        )
        if progress:
            progress(row)
    return {"best": best, "last": last, "history": history, "best_val_loss": best_val}


def _write_logs(out: Path, history: list[dict]) -> None:
    tmp = out / "log.csv.partial"
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=LOG_FIELDS)
        writer.writeheader()
        writer.writerows(history)
    os.replace(tmp, out / "log.csv")
    tmp = out / "log.json.partial"
    tmp.write_text(json.dumps(history, indent=1))
    os.replace(tmp, out / "log.json")


def seed_everything(seed: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed)
