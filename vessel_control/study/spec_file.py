"""
A sweep's spec file: found, read and validated into a :class:`~.spec.SweepSpec`.

Everything is checked before anything runs; an error names the key (``factors.loss``,
``design.samples``, ...), with the closest known name for a misspelt one. What a spec
expands to, its scenarios and trials, is :mod:`vessel_control.study.spec`.
"""

import itertools
import math
import os

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.base import law_name
from vessel_control.core.vessel.model import VesselModel
from vessel_control.params.files import resolve_config
from vessel_control.params.schema import suggest
from vessel_control.study.spec import DISTRIBUTIONS, FACTORS, scaled_matrix, SweepSpec

__all__ = ["DESIGN_METHODS", "FIGURE_KEYS", "SPEC_KEYS", "SUCCESS_KEYS", "load_spec",
           "parse_spec", "resolve_sweep"]

#: The keys of a spec file.
SPEC_KEYS = ("name", "description", "base", "laws", "duration", "seed", "design", "factors",
             "horizons", "divergence_error", "success", "figures")
DESIGN_METHODS = ("lhs", "sobol", "halton")
SUCCESS_KEYS = ("position_rms", "yaw_rms", "tail")
FIGURE_KEYS = ("heatmaps", "boundary")


def _levels(key, factor, value):
    """``(kind, levels or bounds)``: ``("levels", [...])`` or ``(dist, (low, high))``."""
    if isinstance(value, list):
        if not value:
            raise ParameterError(f"{key}: needs at least one level")
        return "levels", [factor.check(f"{key}[{i}]", v) for i, v in enumerate(value)]
    if isinstance(value, dict):
        if len(value) != 1:
            raise ParameterError(f"{key}: a distribution is one of {DISTRIBUTIONS} with its "
                                 f"arguments, got {sorted(value)}")
        (dist, args), = value.items()
        if dist not in DISTRIBUTIONS:
            raise ParameterError(f"{key}.{suggest(str(dist), DISTRIBUTIONS)}: unknown "
                                 f"distribution; one of {DISTRIBUTIONS}")
        where = f"{key}.{dist}"
        if dist == "choice":
            return _levels(where, factor, list(args) if isinstance(args, list) else args)
        if factor.choices:
            raise ParameterError(f"{where}: {factor.name} takes levels (a list), not {dist}")
        if not isinstance(args, list):
            raise ParameterError(f"{where}: arguments must be a list, got {args!r}")
        if dist in ("linspace", "logspace"):
            if len(args) != 3 or isinstance(args[2], bool) or not isinstance(args[2], int) \
                    or args[2] < 1:
                raise ParameterError(f"{where}: needs [low, high, count >= 1], got {args}")
            low, high = (factor.check(f"{where}[{i}]", args[i]) for i in (0, 1))
            if dist == "logspace" and low <= 0.0:
                raise ParameterError(f"{where}: needs low > 0, got {low}")
            grid = (np.linspace(low, high, args[2]) if dist == "linspace"
                    else np.geomspace(low, high, args[2]))
            return "levels", [factor.check(where, float(v)) for v in grid]
        if len(args) != 2:
            raise ParameterError(f"{where}: needs [low, high], got {args}")
        low, high = (factor.check(f"{where}[{i}]", args[i]) for i in (0, 1))
        if not low <= high:
            raise ParameterError(f"{where}: low must be <= high, got {args}")
        if dist == "loguniform" and low <= 0.0:
            raise ParameterError(f"{where}: needs low > 0, got {low}")
        if dist == "integers" and not factor.integer and not (
                float(low).is_integer() and float(high).is_integer()):
            raise ParameterError(f"{where}: needs whole numbers, got {args}")
        return dist, (low, high)
    return "levels", [factor.check(key, value)]


def resolve_sweep(path):
    """
    Find a sweep spec: ``path`` as given, else a packaged one in ``config/sweeps``.

    Raises
    ------
    FileNotFoundError
        Listing the places searched.

    """
    return resolve_config(path, subfolder="sweeps")


def load_spec(path):
    """Read and validate a sweep spec (a file or a packaged name): a :class:`SweepSpec`."""
    import yaml

    full = resolve_sweep(path)
    with open(full, encoding="utf-8") as stream:
        document = yaml.safe_load(stream)
    return parse_spec(document, full)


def _number(key, value, low=None, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value):
        raise ParameterError(f"{key}: must be a finite number, got {value!r}")
    if integer and not float(value).is_integer():
        raise ParameterError(f"{key}: must be a whole number, got {value!r}")
    if low is not None and value < low:
        raise ParameterError(f"{key}: must be >= {low:g}, got {value}")
    return int(value) if integer else float(value)


def parse_spec(document, path="<spec>"):
    """Validate a spec's mapping: a :class:`SweepSpec`, or a ParameterError naming the key."""
    if not isinstance(document, dict):
        raise ParameterError(f"{path}: a sweep spec must be a mapping")
    document = document.get("sweep", document) if set(document) == {"sweep"} else document
    for key in document:
        if key not in SPEC_KEYS:
            raise ParameterError(f"{path}: unknown key {suggest(str(key), SPEC_KEYS)}")
    if "base" not in document:
        raise ParameterError(f"{path}: base: missing (a packaged config or a file)")
    bases = document["base"] if isinstance(document["base"], list) else [document["base"]]
    resolved = []
    for i, base in enumerate(bases):
        try:
            resolved.append(resolve_config(str(base)))
        except FileNotFoundError as exc:
            raise ParameterError(f"{path}: base[{i}]: {exc}") from None
    laws = document.get("laws", ["adaptive", "linearizing"])
    laws = laws if isinstance(laws, list) else [laws]
    try:
        laws = tuple(dict.fromkeys(law_name(str(law)) for law in laws))
    except ParameterError as exc:
        raise ParameterError(f"{path}: laws: {exc}") from None
    duration = _number("duration", document.get("duration", 40.0), low=1e-9)
    seed = _number("seed", document.get("seed", 0), low=0, integer=True)
    design = document.get("design", "grid")
    if design == "grid":
        design = {"method": "grid"}
    elif isinstance(design, dict):
        for key in design:
            if key not in ("samples", "method"):
                raise ParameterError(f"{path}: design: unknown key "
                                     f"{suggest(str(key), ('samples', 'method'))}")
        method = design.get("method", "lhs")
        if method not in DESIGN_METHODS:
            raise ParameterError(f"{path}: design.method: one of {DESIGN_METHODS}, got "
                                 f"{method!r}")
        if "samples" not in design:
            raise ParameterError(f"{path}: design.samples: missing")
        design = {"method": method,
                  "samples": _number("design.samples", design["samples"], 1, True)}
    else:
        raise ParameterError(f"{path}: design: 'grid' or {{samples: N, method: lhs}}, got "
                             f"{design!r}")
    raw = document.get("factors") or {}
    if not isinstance(raw, dict):
        raise ParameterError(f"{path}: factors: must be a mapping of factor names")
    factors = {}
    for name, value in raw.items():
        if name not in FACTORS:
            raise ParameterError(f"{path}: factors: unknown factor "
                                 f"{suggest(str(name), FACTORS)}")
        kind, spec = _levels(f"factors.{name}", FACTORS[name], value)
        if design["method"] == "grid" and kind != "levels":
            raise ParameterError(f"factors.{name}: a grid needs levels (a list, linspace or "
                                 f"logspace), not {kind}")
        factors[name] = (kind, spec)
    horizons = document.get("horizons", [])
    horizons = tuple(_number(f"horizons[{i}]", h, low=0.0) for i, h in enumerate(
        horizons if isinstance(horizons, list) else [horizons]))
    divergence_error = _number("divergence_error", document.get("divergence_error", 50.0),
                               low=1e-9)
    success = {"position_rms": 0.1, "yaw_rms": 0.05, "tail": 0.25}
    for key, value in (document.get("success") or {}).items():
        if key not in SUCCESS_KEYS:
            raise ParameterError(f"{path}: success: unknown key "
                                 f"{suggest(str(key), SUCCESS_KEYS)}")
        success[key] = _number(f"success.{key}", value, low=0.0)
    if not 0.0 < success["tail"] <= 1.0:
        raise ParameterError(f"success.tail: a fraction in (0, 1], got {success['tail']}")
    figures = {"heatmaps": [], "boundary": None}
    for key, value in (document.get("figures") or {}).items():
        if key not in FIGURE_KEYS:
            raise ParameterError(f"{path}: figures: unknown key "
                                 f"{suggest(str(key), FIGURE_KEYS)}")
        pairs = value if key == "heatmaps" else [value]
        for pair in pairs:
            if not (isinstance(pair, list) and len(pair) == 2
                    and all(p in factors for p in pair)):
                raise ParameterError(f"figures.{key}: pairs of varied factors, got {pair!r}")
        figures[key] = [list(p) for p in pairs] if key == "heatmaps" else list(value)
    spec = SweepSpec(name=str(document.get("name", os.path.splitext(os.path.basename(path))[0])),
                     description=str(document.get("description", "")), path=path,
                     bases=tuple(resolved), laws=laws, duration=duration, seed=seed,
                     design=design, factors=factors, horizons=horizons,
                     divergence_error=divergence_error, success=success, figures=figures)
    _check_matrices(spec)
    return spec


def _extremes(spec, names):
    """Every combination of the extreme values of ``names`` (levels or bounds)."""
    values = []
    for name in names:
        if name in spec.factors:
            kind, levels = spec.factors[name]
            values.append(sorted(set(levels)) if kind == "levels" else list(levels))
        else:
            values.append([FACTORS[name].default])
    return [dict(zip(names, combo)) for combo in itertools.product(*values)]


def _check_matrices(spec):
    """
    Refuse a spec whose scaled M is not symmetric positive definite (or D not PD).

    Positive axis scales are congruences and keep definiteness, and the admissible
    off-diagonal scales form an interval, so checking the extreme levels (or bounds)
    of every factor of a matrix is enough for every trial.
    """
    from vessel_control.params.experiments import load_experiment

    for base in spec.bases:
        model = load_experiment(base).plant.model
        for matrix, symmetric in (("M", True), ("D", False)):
            names = [f"{matrix}_scale", f"{matrix}_scale_x", f"{matrix}_scale_y",
                     f"{matrix}_scale_psi", f"{matrix}_offdiag"]
            varied = [n for n in names if n in spec.factors]
            for values in _extremes(spec, names):
                axes = [values[f"{matrix}_scale"] * values[f"{matrix}_scale_{a}"]
                        for a in ("x", "y", "psi")]
                scaled = scaled_matrix(getattr(model, matrix), axes, values[f"{matrix}_offdiag"])
                try:
                    VesselModel(scaled if matrix == "M" else model.M,
                                scaled if matrix == "D" else model.D)
                except ParameterError as exc:
                    shown = ", ".join(f"{n} = {values[n]:g}" for n in varied) or "defaults"
                    keys = ", ".join(f"factors.{n}" for n in varied) or f"factors.{matrix}"
                    kind = "symmetric positive definite" if symmetric else "positive definite"
                    raise ParameterError(f"{keys}: at {shown} the plant's {matrix} is no "
                                         f"longer {kind} ({exc})") from None
