"""
A sweep's specification: its YAML file, validated, and the trials it expands to.

A spec names a base scenario (one or more packaged configs or parameters files), the
laws to compare, the factors with their levels or distributions, and the design: the
full grid of the levels, or ``samples`` points of a seeded space-filling design
(:mod:`scipy.stats.qmc`). Every scenario is run with every base and every law, with
the same seed, so O and L meet the same draws of noise, losses and disturbances.
Everything is checked before anything runs; an error names the key.
"""

from dataclasses import dataclass
import hashlib
import itertools
import json
import math
import os

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.base import law_name
from vessel_control.core.vessel.model import VesselModel
from vessel_control.params.files import resolve_config
from vessel_control.params.schema import suggest

__all__ = ["DISTRIBUTIONS", "DISTURBANCES", "FACTORS", "Factor", "SPEC_KEYS", "SweepSpec",
           "load_spec", "parse_spec", "resolve_sweep", "scaled_matrix", "scenario_seed",
           "trial_key"]

#: Disturbance models a trial can put on the plant ("base": the base config's own).
DISTURBANCES = ("base", "none", "paper", "constant", "gauss_markov")


@dataclass(frozen=True)
class Factor:
    """One factor a sweep can vary: its default (the base scenario), kind and bounds."""

    name: str
    default: object
    description: str
    low: float = None            # inclusive
    high: float = None           # exclusive when high_open
    high_open: bool = False
    integer: bool = False
    choices: tuple = ()

    def check(self, key, value):
        """Return ``value`` checked (float, int or choice), else raise naming ``key``."""
        if self.choices:
            if value not in self.choices:
                raise ParameterError(f"{key}: must be one of {self.choices}, got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{key}: must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f"{key}: must be finite, got {value}")
        if self.integer:
            if not value.is_integer():
                raise ParameterError(f"{key}: must be a whole number, got {value}")
            value = int(value)
        if self.low is not None and value < self.low:
            what = "a scale" if self.name.endswith(("scale", "offdiag")) else "the value"
            raise ParameterError(f"{key}: {what} must be >= {self.low:g}, got {value}")
        if self.high is not None and (value >= self.high if self.high_open else
                                      value > self.high):
            raise ParameterError(f"{key}: must be {'<' if self.high_open else '<='} "
                                 f"{self.high:g}, got {value}")
        return value


def _scale(name, description):
    return Factor(name, 1.0, description, low=0.0)


#: Every factor, by name. A trial's value of each factor not in the spec is its default,
#: which leaves the base scenario as it is.
FACTORS = {f.name: f for f in (
    _scale("M_scale", "true inertia M scaled on every axis (the laws keep their nominal one)"),
    _scale("M_scale_x", "true M scaled on surge: M -> S M S, S = diag(sqrt(s_x, s_y, s_psi))"),
    _scale("M_scale_y", "true M scaled on sway"),
    _scale("M_scale_psi", "true M scaled on yaw"),
    _scale("M_offdiag", "off-diagonal terms of the true M scaled (before the axes)"),
    _scale("D_scale", "true linear damping D scaled on every axis"),
    _scale("D_scale_x", "true D scaled on surge (as M_scale_x)"),
    _scale("D_scale_y", "true D scaled on sway"),
    _scale("D_scale_psi", "true D scaled on yaw"),
    _scale("D_offdiag", "off-diagonal terms of the true D scaled"),
    Factor("coriolis", 0.0, "Coriolis-centripetal C(nu) of the plant, scale (1 = physical)",
           low=0.0),
    Factor("quadratic_damping", 0.0,
           "quadratic damping of the plant, scale of CyberShip II's bis coefficients", low=0.0),
    Factor("disturbance", "base", "disturbance model on the plant", choices=DISTURBANCES),
    _scale("disturbance_scale", "scale of the disturbance"),
    Factor("rate_hz", None, "control (and plant step) rate (Hz); default the base's",
           low=1e-3),
    Factor("delay", 0, "loop delay in whole control periods", low=0, integer=True),
    Factor("loss", 0.0, "probability that a command is lost (the plant holds the last)",
           low=0.0, high=1.0, high_open=True),
    Factor("noise_position", 0.0, "odometry noise std on x and y (m)", low=0.0),
    Factor("noise_yaw", 0.0, "odometry noise std on psi (rad)", low=0.0),
    Factor("noise_velocity", 0.0, "odometry noise std on u and v (m/s)", low=0.0),
    Factor("noise_yaw_rate", 0.0, "odometry noise std on r (rad/s)", low=0.0),
    Factor("offset_x", 0.0, "initial pose offset on x (m)"),
    Factor("offset_y", 0.0, "initial pose offset on y (m)"),
    Factor("offset_psi", 0.0, "initial pose offset on psi (rad)"),
    _scale("nominal_inertia_scale", "controller O's nominal_inertia m_i scaled"),
    Factor("k_p", None, "gain k_p (both laws); default the base's", low=1e-12),
    Factor("k_i", None, "gain k_I (O); default the base's", low=0.0),
    Factor("kappa", None, "leakage kappa (O); default the base's", low=1e-12),
    _scale("lam_scale", "Lambda scaled (both laws)"),
)}

#: Distributions of a factor: sampled designs draw from them, a grid takes their levels.
DISTRIBUTIONS = ("uniform", "loguniform", "integers", "linspace", "logspace", "choice")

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


def scaled_matrix(base, axes, offdiag):
    """
    ``S (B_d + offdiag B_o) S`` with ``S = diag(sqrt(axes))``, shape (3, 3).

    ``B_d`` and ``B_o`` are the diagonal and off-diagonal parts of ``base``: the
    diagonal element i is scaled by ``axes[i]`` and the coupling (i, j) by
    ``offdiag sqrt(axes[i] axes[j])``, so a symmetric positive definite matrix stays
    so under any positive axis scales (a congruence); only ``offdiag`` can break it.
    """
    base = np.asarray(base, dtype=float)
    diagonal = np.diag(np.diag(base))
    s = np.sqrt(np.asarray(axes, dtype=float))
    return (diagonal + offdiag * (base - diagonal)) * np.outer(s, s)


@dataclass(frozen=True)
class SweepSpec:
    """
    A validated sweep specification.

    ``factors`` maps each varied factor to ``(kind, levels or bounds)``; ``bases`` are
    absolute paths of parameters files.
    """

    name: str
    description: str
    path: str
    bases: tuple
    laws: tuple
    duration: float
    seed: int
    design: dict
    factors: dict
    horizons: tuple
    divergence_error: float
    success: dict
    figures: dict

    def scenarios(self):
        """Return the factor values of each scenario: a list of dicts (varied factors only)."""
        names = list(self.factors)
        if self.design["method"] == "grid":
            levels = [self.factors[n][1] for n in names]
            return [dict(zip(names, combo)) for combo in itertools.product(*levels)]
        from scipy.stats import qmc      # scipy.stats costs 0.5 s to import; only here
        n, d = self.design["samples"], max(1, len(names))
        method = self.design["method"]
        if method == "lhs":
            engine = qmc.LatinHypercube(d=d, seed=self.seed)
        elif method == "sobol":
            engine = qmc.Sobol(d=d, scramble=True, seed=self.seed)
        else:
            engine = qmc.Halton(d=d, scramble=True, seed=self.seed)
        if method == "sobol" and n & (n - 1) == 0:
            points = engine.random_base2(int(math.log2(n)))
        else:
            import warnings
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")      # Sobol's balance warning off 2^m
                points = engine.random(n)
        out = []
        for row in points:
            values = {}
            for name, u in zip(names, row):
                kind, spec = self.factors[name]
                values[name] = _draw(FACTORS[name], kind, spec, float(u))
            out.append(values)
        return out

    def trials(self):
        """Every trial: a JSON-ready dict with its index, key, scenario, base, law, seed."""
        out = []
        for i, values in enumerate(self.scenarios()):
            seed = scenario_seed(self.seed, values)
            for base in self.bases:
                for law in self.laws:
                    trial = {"scenario": i, "base": base, "law": law, "seed": seed,
                             "duration": self.duration, "factors": values,
                             "horizons": list(self.horizons),
                             "divergence_error": self.divergence_error,
                             "success": dict(self.success)}
                    trial["key"] = trial_key(trial)
                    trial["trial"] = len(out)
                    out.append(trial)
        return out


def _draw(factor, kind, spec, u):
    """Return the value of ``factor`` at ``u`` in [0, 1) of the design."""
    if kind == "levels":
        return spec[min(len(spec) - 1, int(u * len(spec)))]
    low, high = spec
    if kind == "uniform":
        value = low + u * (high - low)
    elif kind == "loguniform":
        value = math.exp(math.log(low) + u * (math.log(high) - math.log(low)))
    else:                                      # integers, inclusive
        value = int(low) + min(int(high) - int(low), int(u * (int(high) - int(low) + 1)))
    return int(round(value)) if factor.integer else float(value)


def scenario_seed(seed, values):
    """
    Return the seed of a scenario: a hash of the spec's seed and the scenario's factor values.

    Not of its index, so growing a grid or reordering factors keeps every scenario's
    draws (and its stored rows) as they were. A 32-bit integer.
    """
    text = json.dumps({"seed": seed, "factors": values}, sort_keys=True, default=float)
    return int(hashlib.sha256(text.encode("utf-8")).hexdigest()[:8], 16)


def trial_key(trial):
    """Return a content hash of what a trial computes (not its index): 16 hex digits."""
    content = {k: trial[k] for k in ("base", "law", "seed", "duration", "factors", "horizons",
                                     "divergence_error", "success")}
    content["base"] = os.path.basename(content["base"])
    text = json.dumps(content, sort_keys=True, default=float)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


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
