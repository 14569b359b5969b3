"""Train a learned authority baseline with stable-baselines3 PPO on ``BiCAST/SharedControl-v1``.

    python benchmarks/tools/train_rl.py --kind ppo --timesteps 300000 --max-wall-s 3300 --seed 0 \
        --eval-every 30000 --model policies/ppo_shared_control.zip --name ppo_shared_control
    python benchmarks/tools/train_rl.py --kind mao --timesteps 150000 --max-wall-s 1080 --seed 0 \
        --eval-every 30000 --model policies/mao_switch.zip --name mao_switch

(the shipped models' runs: 50 and 19 min on one core of the 2-core machine, policies/PPO_MODEL_CARD.md).

``--kind ppo``: continuous α per arm (``NormalizedAlpha``, Box(−1, 1, (2,))); ``--kind mao``: a
binary switch per arm (``BinaryAlpha``, MultiBinary(2), α ∈ {0, 0.9}), after Mao & Zhang 2025
(assumptions in ``bicast_sim.authority.learned``).

Training env: ``--n-envs`` ``MixedSharedControl`` in a ``DummyVecEnv`` (one process: the machine's
other core is someone else's), each drawing per episode a task from A, B, C and an operator from
the populations of ``--population-seeds`` (not the study's seed, so the study's operators are held
out). Sub-env i is seeded ``seed + i``; PPO and torch with ``seed``.

PPO hyperparameters: stable-baselines3's defaults (lr 3e-4, batch 64, 10 epochs, γ 0.99, GAE λ
0.95, clip 0.2, ent_coef 0, MultiInputPolicy with two 64-unit layers for π and V) except
``n_steps`` = ``--n-steps`` per sub-env (512 × 4 envs = SB3's default rollout of 2048). All free;
none tuned. Reward: ``SharedControlReward()``'s defaults.

``--max-wall-s`` stops the learning (its evaluations included) after that many seconds, for a run
that has to fit a wall-clock budget on a shared machine.

Evaluation every ``--eval-every`` steps: the deterministic policy on a fixed set of episodes
(tasks A, B, C × ``--eval-participants`` operators of population ``--eval-population-seed``, reset
seeds 1000 + k), beside constant α 0.5 and 0.9 on the same episodes. The checkpoint with the best
mean evaluation return is kept as ``--model``; the last beside it (``*_last.zip``). Writes
``benchmarks/results/NAME_curve.csv`` (evaluations), ``NAME_train_log.csv`` (rollouts),
``NAME_curve.png`` and ``NAME_train.json`` (settings, wall time, steps/s, versions, final numbers).
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import time
from pathlib import Path

import numpy as np
import torch

from bicast_sim.env.mixed import MixedSharedControl
from bicast_sim.env.shared_control import SharedControlEnv
from bicast_sim.env.wrappers import BinaryAlpha, NormalizedAlpha

RESULTS = Path(__file__).resolve().parents[1] / "results"


def wrap(env, kind: str):
    return NormalizedAlpha(env) if kind == "ppo" else BinaryAlpha(env)


def make_train_env(kind: str, rank: int, args):
    def make():
        from stable_baselines3.common.monitor import Monitor

        env = MixedSharedControl(
            tasks=tuple(args.tasks.split(",")),
            participants=args.participants,
            population_seeds=tuple(int(s) for s in args.population_seeds.split(",")),
            time_limit_s=args.time_limit_s,
        )
        return Monitor(wrap(env, kind))

    return make


def eval_episodes(args) -> list[dict]:
    return [
        {"task": task, "participant": p, "seed": 1000 + k}
        for k, (task, p) in enumerate(
            (t, p) for t in args.tasks.split(",") for p in range(args.eval_participants)
        )
    ]


class Evaluator:
    """Runs the fixed evaluation episodes for a policy ``act(obs) -> env action``."""

    def __init__(self, kind: str, args):
        self.kind, self.episodes = kind, eval_episodes(args)
        self.envs = {
            (e["task"], e["participant"]): SharedControlEnv(
                task=e["task"],
                participant=e["participant"],
                population_seed=args.eval_population_seed,
                time_limit_s=args.time_limit_s,
            )
            for e in self.episodes
        }

    def run(self, act, wrapped: bool = True) -> dict:
        returns, success, ct, cc = [], [], [], []
        for e in self.episodes:
            base = self.envs[(e["task"], e["participant"])]
            env = wrap(base, self.kind) if wrapped else base
            obs, _ = env.reset(seed=e["seed"])
            total, done = 0.0, False
            while not done:
                obs, r, terminated, truncated, info = env.step(act(obs))
                total += r
                done = terminated or truncated
            returns.append(total)
            success.append(float(info["success"] and info["collisions"] <= 5))
            ct.append(info["time_s"])
            cc.append(info["collisions"])
        return {
            "return_mean": float(np.mean(returns)),
            "return_sd": float(np.std(returns)),
            "success_rate": float(np.mean(success)),
            "completion_time_s": float(np.mean(ct)),
            "collisions": float(np.mean(cc)),
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kind", choices=("ppo", "mao"), default="ppo")
    parser.add_argument("--timesteps", type=int, default=300_000)
    parser.add_argument(
        "--max-wall-s",
        type=float,
        default=0.0,
        help="stop training after this many seconds of learning (0: none); the run then has fewer "
        "than --timesteps steps, which the results say",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-envs", type=int, default=4)
    parser.add_argument("--n-steps", type=int, default=512, help="rollout steps per sub-env")
    parser.add_argument("--tasks", default="A,B,C")
    parser.add_argument("--participants", type=int, default=8)
    parser.add_argument("--population-seeds", default="0,1")
    parser.add_argument("--eval-every", type=int, default=25_000)
    parser.add_argument("--eval-participants", type=int, default=3)
    parser.add_argument("--eval-population-seed", type=int, default=3)
    parser.add_argument("--time-limit-s", type=float, default=60.0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--model", required=True, help="where the best model goes (.zip)")
    parser.add_argument("--name", required=True, help="prefix of the results files")
    parser.add_argument("--results", default=str(RESULTS))
    args = parser.parse_args()

    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(args.threads)
    results, model_path = Path(args.results), Path(args.model)
    results.mkdir(parents=True, exist_ok=True)
    model_path.parent.mkdir(parents=True, exist_ok=True)
    vec = DummyVecEnv([make_train_env(args.kind, i, args) for i in range(args.n_envs)])
    vec.seed(args.seed)
    model = PPO(
        "MultiInputPolicy", vec, n_steps=args.n_steps, seed=args.seed, device="cpu", verbose=0
    )
    evaluator = Evaluator(args.kind, args)
    start = time.perf_counter()
    baselines = {
        f"alpha{a:g}": evaluator.run(lambda _obs, a=a: np.full(2, a), wrapped=False)
        for a in (0.5, 0.9)
    }
    print("constant-α references:", json.dumps(baselines))
    curve, rollouts = [], []
    best = {"return_mean": -np.inf}

    def evaluate(steps: int) -> None:
        nonlocal best
        row = evaluator.run(lambda obs: model.predict(obs, deterministic=True)[0])
        row = {"timesteps": steps, "wall_s": round(time.perf_counter() - start, 1), **row}
        curve.append(row)
        print(json.dumps(row), flush=True)
        if row["return_mean"] > best["return_mean"]:
            best = row
            model.save(model_path)
        _write_csv(results / f"{args.name}_curve.csv", curve)  # as it goes: a killed run keeps it

    class Curves(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps // args.eval_every > len(curve) - 1:
                evaluate(self.num_timesteps)
            return not (args.max_wall_s and time.perf_counter() - train_start > args.max_wall_s)

        def _on_rollout_end(self) -> None:
            buf = self.model.ep_info_buffer
            if buf:
                rollouts.append(
                    {
                        "timesteps": self.num_timesteps,
                        "wall_s": round(time.perf_counter() - start, 1),
                        "ep_return_mean": float(np.mean([e["r"] for e in buf])),
                        "ep_length_mean": float(np.mean([e["l"] for e in buf])),
                        "episodes": len(buf),
                    }
                )

    train_start = time.perf_counter()
    evaluate(0)
    model.learn(total_timesteps=args.timesteps, callback=Curves())
    train_s = time.perf_counter() - train_start
    evaluate(model.num_timesteps)
    last_path = model_path.with_name(model_path.stem + "_last.zip")
    model.save(last_path)
    wall_s = time.perf_counter() - start

    _write_csv(results / f"{args.name}_curve.csv", curve)
    _write_csv(results / f"{args.name}_train_log.csv", rollouts)
    _plot(results / f"{args.name}_curve.png", curve, rollouts, baselines, args)
    import gymnasium
    import stable_baselines3

    summary = {
        "kind": args.kind,
        "settings": vars(args),
        "ppo_hyperparameters": {
            k: getattr(model, k)
            for k in (
                "n_steps",
                "batch_size",
                "n_epochs",
                "gamma",
                "gae_lambda",
                "ent_coef",
                "vf_coef",
                "max_grad_norm",
            )
        }
        | {"learning_rate": model.learning_rate, "clip_range": 0.2, "net_arch": "SB3 default"},
        "timesteps": int(model.num_timesteps),
        "stopped_by_wall_budget": bool(model.num_timesteps < args.timesteps),
        "train_wall_s": round(train_s, 1),
        "total_wall_s": round(wall_s, 1),
        "steps_per_s": round(model.num_timesteps / train_s, 1),
        "best": best,
        "final": curve[-1],
        "constant_alpha_references": baselines,
        "model": str(model_path),
        "model_bytes": model_path.stat().st_size,
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "threads": args.threads,
        "versions": {
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "gymnasium": gymnasium.__version__,
            "python": platform.python_version(),
        },
    }
    (results / f"{args.name}_train.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps({k: summary[k] for k in ("timesteps", "train_wall_s", "steps_per_s")}))
    print(f"best eval return {best['return_mean']:.3f} at {best.get('timesteps')} steps")


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        path.write_text("")
        return
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _plot(path: Path, curve, rollouts, baselines, args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    steps = [r["timesteps"] for r in curve]
    ax.errorbar(
        steps,
        [r["return_mean"] for r in curve],
        yerr=[r["return_sd"] for r in curve],
        marker="o",
        capsize=3,
        label=f"{args.kind} (deterministic)",
    )
    for (name, ref), style in zip(baselines.items(), ("--", ":"), strict=False):
        ax.axhline(ref["return_mean"], color="grey", linestyle=style, label=f"constant {name}")
    ax.set_xlabel("timesteps")
    ax.set_ylabel("evaluation return (mean ± SD)")
    ax.set_title(
        f"{len(eval_episodes(args))} held-out episodes (population {args.eval_population_seed})"
    )
    ax.legend(fontsize=8)
    if rollouts:
        ax2.plot([r["timesteps"] for r in rollouts], [r["ep_return_mean"] for r in rollouts])
    ax2.set_xlabel("timesteps")
    ax2.set_ylabel("training episode return (last 100)")
    ax2.set_title(f"seed {args.seed}, {args.n_envs} envs")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
