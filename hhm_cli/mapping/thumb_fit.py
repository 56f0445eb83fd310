"""The thumb's joint map fitted where it matters: in the transition band, to the Cartesian
targets the mapping blends into.

Inside a pair's band the slave thumb goes from the joint-mapped configuration (eq. 24) to the
one whose tip is the Cartesian target (eqs. 20-23). The further apart the two are, the more
the thumb must move while k rises, and the larger its steps (issue 11 measured 18-168x the
master's step on the PSYONIC Ability with a guessed thumb map). So after the build, the
thumb map is fitted again, by the same search as :mod:`hhm_cli.model.pair_init`, to

    min  sum_t f_t | p_s(clamp(scale * q_m,t[source] + offset)) - c(p_m(q_m,t)) |^2

over master thumb samples whose tip lies in some pair's H_s (f_t > 0, eq. 10: the thumb's
own transition value), ``c`` the Cartesian target of the pair with the largest f_t: the map
that makes the joint-mapped thumb already sit where the band takes it.

Where the pair keeps the separation (``mapping.separation: kept``) the thumb's target is not
a function of the thumb alone: it is the mapped midpoint of the two master tips plus the
thumb's rotated, unscaled offset from it (the compiled pipeline's ``_pair_target``). Each
thumb sample is then paired with a master finger sample whose tip is also in that H_s, and
weighted by the pair's transition value min(f_t, f_f) (eq. 11), as the mapping weighs it.
Fitting such a pair to eq. (23)'s scaled targets instead fits the thumb to places the band
never takes it.

:func:`init_pair` is ``hhm pair init``: fit (:mod:`hhm_cli.model.pair_init`), write,
build, fit the thumb to the band, and rewrite the pair file with the band fit when it lowers
the band residual (both residuals go into the file). The artifact of the final file is built
again on first use (its input hash includes the pair file).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hhm_cli.errors import HandFileError
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.model.hand_file import given_hand_path
from hhm_cli.model.pair_file import load_pair
from hhm_cli.model.pair_init import (
    FitProblem,
    FittedJoint,
    PairFit,
    fit_files,
    fit_map,
    read_settings,
    settings_file,
    write_pair,
)

BAND_SAMPLES = 20_000
"""Master thumb configurations drawn; those in some H_s are the fit's samples."""
MIN_BAND_SAMPLES = 50


@dataclass(frozen=True)
class BandFit:
    """The thumb map before and after the band fit, by the band residual (mm)."""

    before_rms_mm: float
    after_rms_mm: float
    after_max_mm: float
    entries: tuple[tuple[str, str, float, float], ...]
    """(slave joint, master source, scale, offset rad) of the fitted thumb map."""
    samples: int


def band_problem(mapper: HybridMapper, seed: int = 0) -> FitProblem | None:
    """The thumb's fit problem in the band; None if too few master thumb samples reach an
    H_s (then the general fit stands)."""
    m_chain = mapper.master.finger("thumb")
    s_chain = mapper.slave.finger("thumb")
    rng = np.random.default_rng(seed)
    q = rng.uniform(m_chain.lower_rad, m_chain.upper_rad, (BAND_SAMPLES, m_chain.n_joints))
    tips = m_chain.tip_positions(q)
    pairs = mapper.pair_runtimes
    if not pairs:
        return None
    f = np.column_stack([p.transition.value(tips) for p in pairs])
    best = np.argmax(f, axis=1)
    weight = f[np.arange(len(q)), best]
    inside = weight > 0.0
    if inside.sum() < MIN_BAND_SAMPLES:
        return None
    q, tips, best, weight = q[inside], tips[inside], best[inside], weight[inside]
    target = np.empty((len(q), 3))
    for j, p in enumerate(pairs):
        sel = best == j
        if not p.cartesian.keep_separation:
            target[sel] = p.cartesian.apply(tips[sel])
            continue
        finger_tips, finger_f = _finger_band_samples(mapper, p, rng)
        if len(finger_tips) == 0:  # no finger tip reaches this H_s: the pair never blends
            weight[sel] = 0.0
            target[sel] = tips[sel]
            continue
        pick = rng.integers(len(finger_tips), size=int(sel.sum()))
        target[sel] = kept_thumb_targets(p.cartesian, tips[sel], finger_tips[pick])
        weight[sel] = np.minimum(weight[sel], finger_f[pick])  # eq. (11)
    keep = weight > 0.0
    if keep.sum() < MIN_BAND_SAMPLES:
        return None
    return FitProblem(m_chain, s_chain, q[keep], target[keep], weight[keep])


def kept_thumb_targets(cartesian, thumb_m: np.ndarray, finger_m: np.ndarray) -> np.ndarray:
    """(N, 3) the slave thumb's targets of a pair that keeps the separation, for (N, 3) master
    thumb and finger tips: the Cartesian map of their midpoint plus the thumb's offset from
    it, rotated into the slave's {G} and not scaled."""
    mid = 0.5 * (thumb_m + finger_m)
    return cartesian.apply(mid) + (thumb_m - mid) @ cartesian.rotation.T


def _finger_band_samples(mapper: HybridMapper, pair, rng) -> tuple[np.ndarray, np.ndarray]:
    """Master finger tips of ``pair`` drawn within the limits whose transition value is
    positive, with that value."""
    chain = mapper.master.finger(pair.master_finger)
    q = rng.uniform(chain.lower_rad, chain.upper_rad, (BAND_SAMPLES, chain.n_joints))
    tips = chain.tip_positions(q)
    f = pair.transition.value(tips)
    return tips[f > 0.0], f[f > 0.0]


def fit_thumb_to_band(mapper: HybridMapper, seed: int = 0) -> BandFit | None:
    """Fit the thumb map in the band (module docstring); compare with the mapper's own."""
    problem = band_problem(mapper, seed)
    if problem is None:
        return None
    m_names = problem.m.joint_names
    current = {e.slave_joint: e for e in mapper.pair.joint_map}
    names = problem.s.joint_names
    sources = [m_names.index(current[n].source) for n in names]
    before = problem.distances_mm(
        sources,
        np.array([current[n].scale for n in names]),
        np.array([current[n].offset_rad for n in names]),
    )[0]
    new_sources, params = fit_map(problem)
    scale, offset = problem.unpack(new_sources, params)
    after, after_max = problem.distances_mm(new_sources, scale, offset)
    entries = tuple(
        (n, m_names[i], float(scale[j]), float(offset[j]))
        for j, (n, i) in enumerate(zip(names, new_sources))
    )
    return BandFit(before, after, after_max, entries, len(problem.q_m))


def init_pair(
    master_path: str | Path,
    slave_path: str | Path,
    output: str | Path,
    finger_map: dict[str, str] | None = None,
    name: str | None = None,
    progress: Callable[[str, float], None] | None = None,
    settings: str | Path | None = None,
) -> tuple[PairFit, BandFit | None]:
    """``hhm pair init`` (module docstring): the pair file written, and the band fit.

    ``master_path``, ``slave_path``: shipped hands by name or files by path.
    ``settings``: a file of ``build`` and ``mapping`` sections (:func:`read_settings`), a
    shipped one's name, ``paper`` for none, or None for ``default``
    (:func:`~hhm_cli.model.pair_init.settings_file`), written into the pair before the band
    is built, so that the thumb is fitted to the band the pair will map with (a wider s, a
    master margin), not to another one."""
    from hhm_cli.build.builder import ensure_artifact

    settings = settings_file(settings)
    settings_text = read_settings(settings) if settings is not None else ""
    master_path, slave_path = given_hand_path(master_path), given_hand_path(slave_path)
    fit = replace(fit_files(master_path, slave_path, finger_map), settings_text=settings_text)
    if settings_text:  # the settings' values, checked before the build and the output
        check = Path(output).with_name(f".{Path(output).name}.settings-check.yaml")
        try:
            write_pair(fit, check, name)
            load_pair(check)
        except HandFileError as exc:  # name the user's file, not the scratch one
            raise HandFileError(settings, exc.key, exc.problem) from None
        finally:
            check.unlink(missing_ok=True)
    write_pair(fit, output, name)
    built = ensure_artifact(output, progress=progress)
    band = fit_thumb_to_band(HybridMapper(built.artifact, load_pair(output)))
    if band is None:
        note = "thumb: too few master thumb samples reach an H_s for a band fit"
        fit = replace(fit, notes=(note,))
    elif band.after_rms_mm < band.before_rms_mm:
        thumb = next(f for f in fit.fits if f.role == "thumb")
        refit = replace(
            thumb,
            joints=tuple(FittedJoint(*e) for e in band.entries),
            rms_mm=band.after_rms_mm,
            max_mm=band.after_max_mm,
            frame=f"refitted in the band to the Cartesian targets, {band.samples} samples in "
            f"H_s; before: {band.before_rms_mm:.2f} mm",
        )
        fit = replace(fit, fits=tuple(refit if f is thumb else f for f in fit.fits))
    else:
        note = (
            f"thumb: the band fit ({band.after_rms_mm:.2f} mm to the Cartesian targets) did "
            f"not improve on this map's {band.before_rms_mm:.2f} mm; kept"
        )
        fit = replace(fit, notes=(note,))
    write_pair(fit, output, name)
    return fit, band
