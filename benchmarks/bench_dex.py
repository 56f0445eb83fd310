"""Side by side with dex-retargeting on the Allegro: per-frame time on the same motion, one
thread, interleaved frame by frame (issue 14). Optional: dex-retargeting is never a dependency.

Run (in an environment that has both hhm and ``dex-retargeting``, which needs torch):
``python benchmarks/bench_dex.py [--repeats 3]``. Without dex-retargeting it says so and exits.

The human hand is the paradigmatic master on the 801-frame motion; dex-retargeting's vector
retargeting (its shipped Allegro teleop settings: palm-to-tip vectors of thumb, index, middle
and ring, scaling 1.6, low-pass 0.2) gets those vectors from the master's forward kinematics, as
its MediaPipe input would carry them (keypoints 0, 4, 8, 12, 16). The robot is the same Allegro
URDF that hhm's pair uses. Only speed is compared here; docs/benchmarks.md says so.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, stats

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

PAIR = "hands/paradigmatic_allegro.yaml"
TIPS = {"thumb": 4, "index": 8, "middle": 12, "ring": 16}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if importlib.util.find_spec("dex_retargeting") is None:
        print("dex-retargeting is not installed: nothing to compare (pip install dex-retargeting)")
        return
    import numpy as np
    import torch
    from dex_retargeting.retargeting_config import RetargetingConfig

    from hhm_cli.evaluation.motion import tips_to_tips
    from hhm_cli.io.batch import load_mapper

    torch.set_num_threads(1)
    mapper = load_mapper(pair_file=PAIR)
    chains = {f.role: f.chain for f in mapper.pair.slave.fingers}
    urdf = str(chains["thumb"].model_path)
    base = chains["thumb"].base_frame
    tips = [chains[role].tip_frame for role in TIPS]
    config = RetargetingConfig(
        type="vector",
        urdf_path=urdf,
        target_origin_link_names=[base] * len(tips),
        target_task_link_names=tips,
        target_link_human_indices=np.array([[0] * len(tips), list(TIPS.values())]),
        scaling_factor=1.6,
        low_pass_alpha=0.2,
    )
    dex = config.build()
    q = tips_to_tips(801).q
    master = mapper.master
    keypoints = np.zeros((len(q), 21, 3))
    for role, index in TIPS.items():
        keypoints[:, index] = master.finger(role).tip_positions(q[:, master.slices[role]])
    indices = dex.optimizer.target_link_human_indices
    ref = keypoints[:, indices[1], :] - keypoints[:, indices[0], :]
    mapper.map(q[0])
    dex.retarget(ref[0])
    t_hhm, t_dex = [], []
    for _ in range(args.repeats):
        mapper.reset()
        dex.reset()
        for row, vec in zip(q, ref):
            t0 = time.perf_counter()
            mapper.map(row)
            t1 = time.perf_counter()
            dex.retarget(vec)
            t2 = time.perf_counter()
            t_hhm.append(t1 - t0)
            t_dex.append(t2 - t1)
    h, d = stats(np.array(t_hhm)), stats(np.array(t_dex))
    t0 = time.perf_counter()
    mapper.map_batch(q)
    batch = time.perf_counter() - t0
    print(f"machine: {machine()}, one thread")
    print(f"command: python benchmarks/bench_dex.py --repeats {args.repeats}")
    print(f"slave: {urdf}; 801-frame motion x {args.repeats}, interleaved per frame")
    for label, t in (("hhm map", h), ("dex-retargeting vector", d)):
        print(
            f"  {label:24s} mean {t['mean_ms']:.4f} ms, p50 {t['median_ms']:.4f}, "
            f"p99 {t['p99_ms']:.4f}"
        )
    print(f"  ratio of means: hhm map is {d['mean_ms'] / h['mean_ms']:.0f}x faster per frame")
    print(
        f"  hhm map_batch: {batch / len(q) * 1e3:.4f} ms per frame, "
        f"{d['mean_ms'] / (batch / len(q) * 1e3):.0f}x dex-retargeting's per-frame loop"
    )


if __name__ == "__main__":
    main()
