"""Regenerate docs/build.md's RBF table: the paper's linear-RBF transition (eq. 10) of the
seed pair as built, evaluated at fresh area-uniform points of both surfaces (seed 99, not the
nodes' seed), with the vertices alone as nodes, with the uniform surface nodes, and as the
build makes it (the surface nodes refined where the error is largest).

    python scripts/rbf_table.py
"""

from __future__ import annotations

import numpy as np

from hhm_cli.build.builder import ensure_artifact
from hhm_cli.build.hull import REFINE_ROUNDS, SURFACE_NODES, RbfTransition, surface_points
from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE


def main() -> None:
    artifact = ensure_artifact(DEFAULT_PAIR_FILE).artifact
    p = artifact.params
    own = "".join(f" ({finger}: {value:g})" for finger, value in p.finger_scales)
    print(f"s = {p.scale:g}{own}, d = {p.granularity_m * 1e3:g} mm")
    print(
        "| pair | nodes | f on ∂H (should be 1) | f on ∂H_s (should be 0) "
        "| ∂H_s points with clipped f > 0.1 |\n|---|---|---|---|---|"
    )
    for pair in artifact.pairs:
        variants = (
            ("vertices", (0, 0)),
            (f"vertices + {SURFACE_NODES} per surface", (SURFACE_NODES, 0)),
            (f"+ {REFINE_ROUNDS} refinement rounds (as built)", None),
        )
        for label, args in variants:
            rbf = (
                pair.rbf
                if args is None
                else RbfTransition.fit(pair.master.hull, pair.master.scaled, *args)
            )
            rng = np.random.default_rng(99)
            inner = rbf.rbf(surface_points(rbf.inner, 20000, rng))
            outer = rbf.rbf(surface_points(rbf.outer, 20000, rng))
            share = 100 * (np.clip(outer, 0, 1) > 0.1).mean()
            print(
                f"| thumb-{pair.finger} | {label} ({len(rbf.nodes_m)}) | {inner.min():.3f} – "
                f"{inner.max():.3f} | {outer.min():.3f} – {outer.max():.3f} | {share:.1f} % |"
            )


if __name__ == "__main__":
    main()
