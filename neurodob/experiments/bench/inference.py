"""NeuroDOB inference per step: the folded, compiled runtime against torch eager at batch 1."""
from __future__ import annotations

import numpy as np

from neurodob.experiments.bench.core import MIN_REPEATS, Context, Section, timed


def _bench_inference(ckpt: dict, ctrl, n: int, reps: int) -> "Section":
    """µs per call of the runtime (FoldedMLP.run and the whole controller step) and torch eager: the three
    loops alternate within each of ``reps`` repetitions; medians, ``torch_over_runtime`` per repetition."""
    import torch

    from neurodob import signals as S
    from neurodob.learning.runtime import FoldedMLP
    from neurodob.learning.train import build_model

    sec = Section()
    net = FoldedMLP.from_checkpoint(ckpt)
    net.input_buffer[:] = 0.01
    obs = np.zeros(S.N_OBS)
    obs[:4] = (0.05, -0.02, 0.01, 0.003)
    obs[S.SPEED] = 13.9

    def loop_run():
        run = net.run
        for _ in range(n):
            run()

    def loop_step():
        step = ctrl.step
        for _ in range(n):
            step(obs)

    model = build_model(ckpt)
    model.eval()
    xt = torch.full((1, net.n_in), 0.01, dtype=next(model.parameters()).dtype)
    n_t = max(n // 10, 200)

    def loop_torch():
        with torch.no_grad():
            for _ in range(n_t):
                model(xt)

    prev = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        loop_torch()  # warm-up
        loop_run()
        loop_step()
        runs, steps, torches = [], [], []
        for _ in range(max(reps, MIN_REPEATS)):
            runs.append(timed(loop_run) / n)
            steps.append(timed(loop_step) / n)
            torches.append(timed(loop_torch) / n_t)
        X = np.random.default_rng(0).standard_normal((256, net.n_in)) * 0.05
        Xs = (X - np.asarray(ckpt["input_mean"])) / np.asarray(ckpt["input_std"])
        with torch.no_grad():
            ref = model(torch.from_numpy(Xs).to(xt.dtype)).double().numpy() * ckpt["target_std"] + ckpt["target_mean"]
        diff = float(np.max(np.abs(net.batch(X) - ref)))
    finally:
        torch.set_num_threads(prev)
    sec.median("neurodob_inference_us", [t * 1e6 for t in steps])
    sec.median("neurodob_mlp_run_us", [t * 1e6 for t in runs])
    sec.median("torch_eager_batch1_us", [t * 1e6 for t in torches])
    sec.median("torch_over_runtime", [a / b for a, b in zip(torches, runs)])
    sec.values["runtime_vs_torch_max_abs_diff_rad"] = diff
    return sec


def section(ctx: Context) -> Section:
    if ctx.ckpt is None or "neurodob" not in ctx.ctrls:
        return Section().lack("neurodob_inference_us", "no NeuroDOB model")
    return _bench_inference(ctx.ckpt, ctx.ctrls["neurodob"], 5_000 if ctx.quick else 20_000, min(ctx.reps, 7))
