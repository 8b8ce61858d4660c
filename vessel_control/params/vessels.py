"""
Vessel descriptions: the presets of ``config/vessels/`` and files like them.

A vessel description is a YAML mapping (no ``ros__parameters``: it describes a vessel,
not a node)::

    name: supply                  # free text
    units: SI                     # SI, or bis (Fossen's non-dimensional system)
    mass: 6.0e6                   # m (kg; 1 in bis)
    length: 76.2                  # L (m; 1 in bis)
    beam: 18.0                    # B (m; B/L in bis), optional: the live view's hull
    M: [[...], [...], [...]]      # inertia incl. added mass, symmetric positive definite
    D: [[...], [...], [...]]      # linear damping, positive semi-definite
    model: paper                  # paper (M nu_dot + D nu = tau) or fossen (C and D_n too)
    coriolis: true                # fossen: Coriolis-centripetal terms of M
    quadratic_damping: {X_|u|u: -1.3274, ...}   # fossen: Fossen's names, in ``units``
    tau_max: [X, Y, N]            # per-axis capacity (N, N, N m; .inf: none given)

:func:`load_vessel` reads one by preset name (``supply``) or path and checks it; every
error names the file and the field. :meth:`VesselDescription.model` returns the core's
:class:`~vessel_control.core.vessel.model.VesselModel` or
:class:`~vessel_control.core.vessel.model.FossenModel`. No rclpy.
"""

from dataclasses import dataclass
import math

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.vessel.model import CYBERSHIP2_QUADRATIC, FossenModel, VesselModel
from vessel_control.params.files import resolve_config
from vessel_control.params.schema import suggest

__all__ = ["PRESETS", "UNITS", "VESSEL_FIELDS", "VESSEL_KINDS", "VesselDescription",
           "load_vessel", "vessel_from_mapping"]

#: The presets shipped in ``config/vessels/``.
PRESETS = ("paper", "supply", "cybership2")
UNITS = ("SI", "bis")
VESSEL_KINDS = ("paper", "fossen")
#: Fields of a description, required or not.
VESSEL_FIELDS = {"name": True, "units": True, "mass": True, "length": True, "beam": False,
                 "M": True, "D": True, "model": False, "coriolis": False,
                 "quadratic_damping": False, "tau_max": False}
#: Smallest eigenvalue of D's symmetric part that still counts as >= 0, relative to its
#: largest (the rounding of coefficients written to a few digits).
_PSD_TOLERANCE = 1e-12


@dataclass(frozen=True)
class VesselDescription:
    """
    One vessel, checked: see the module's format.

    Attributes
    ----------
    name, units : str
        Free text; ``SI`` or ``bis``.
    mass, length : float
        m (kg) and L (m), > 0 (1 and 1 in bis).
    beam : float or None
        B (m, B/L in bis), > 0; None where the description gives none.
    M, D : ndarray, shape (3, 3)
        Inertia (kg, kg m, kg m^2) and linear damping (kg/s, kg m/s, kg m^2/s), in
        ``units``.
    kind : str
        ``paper`` or ``fossen``.
    coriolis : bool
        fossen: whether C(nu) is modelled.
    quadratic : dict
        fossen: quadratic damping coefficients by Fossen's names (missing ones 0).
    tau_max : tuple of 3 float
        Capacity per axis (N, N, N m), > 0, inf where none is given.
    source : str
        The file it was read from.

    """

    name: str
    units: str
    mass: float
    length: float
    M: np.ndarray
    D: np.ndarray
    kind: str = "paper"
    coriolis: bool = False
    quadratic: dict = None
    tau_max: tuple = (math.inf, math.inf, math.inf)
    source: str = ""
    beam: float = None

    def model(self, coriolis=1.0, quadratic=1.0):
        """
        Return the core's model of this vessel.

        Parameters
        ----------
        coriolis, quadratic : float
            fossen: scales of C(nu) and of the quadratic damping (the plant's
            ``model.coriolis`` and ``model.quadratic_damping``); 1 is the vessel.

        Returns
        -------
        VesselModel or FossenModel

        """
        try:
            if self.kind == "paper":
                return VesselModel(self.M, self.D)
            coefficients = dict.fromkeys(CYBERSHIP2_QUADRATIC, 0.0)
            coefficients.update(self.quadratic or {})
            return FossenModel(self.M, self.D, coriolis=coriolis if self.coriolis else 0.0,
                               quadratic=quadratic, coefficients=coefficients)
        except ParameterError as exc:
            raise ParameterError(f"{self.source}: {exc}") from exc


def _number(where, field, value, positive=False, allow_inf=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where}: {field} must be a number, got {value!r}")
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise ParameterError(f"{where}: {field} must be finite, got {value}")
    if positive and not value > 0.0:
        raise ParameterError(f"{where}: {field} must be > 0, got {value:g}")
    return value


def _matrix(where, field, value):
    rows = value if isinstance(value, list) else None
    if rows is None or len(rows) != 3 or not all(
            isinstance(row, list) and len(row) == 3 for row in rows):
        raise ParameterError(f"{where}: {field} must be 3 rows of 3 numbers, got {value!r}")
    return np.array([[_number(where, f"{field}[{i}][{j}]", x) for j, x in enumerate(row)]
                     for i, row in enumerate(rows)])


def _inertia(where, M):
    if not np.allclose(M, M.T, rtol=1e-12, atol=0.0):
        raise ParameterError(f"{where}: M must be symmetric, got {M.tolist()}")
    smallest = np.linalg.eigvalsh(M).min()
    if not smallest > 0.0:
        raise ParameterError(f"{where}: M must be positive definite, its smallest "
                             f"eigenvalue is {smallest:.6g}")
    return M


def _damping(where, D):
    # x^T D x >= 0 for every x: the semi-definiteness of D's symmetric part.
    eigenvalues = np.linalg.eigvalsh(0.5 * (D + D.T))
    if eigenvalues.min() < -_PSD_TOLERANCE * max(1.0, abs(eigenvalues).max()):
        raise ParameterError(f"{where}: D must be positive semi-definite, the smallest "
                             f"eigenvalue of its symmetric part is {eigenvalues.min():.6g}")
    return D


def vessel_from_mapping(document, where="vessel"):
    """
    Check a description's mapping and return its :class:`VesselDescription`.

    Parameters
    ----------
    document : dict
        The YAML mapping (module docstring).
    where : str
        Named in front of every error (the file).

    Raises
    ------
    ParameterError
        Naming ``where`` and the field.

    """
    if not isinstance(document, dict):
        raise ParameterError(f"{where}: a vessel description must be a mapping of fields, "
                             f"got {type(document).__name__}")
    unknown = sorted(set(map(str, document)) - set(VESSEL_FIELDS))
    if unknown:
        raise ParameterError(f"{where}: unknown field(s): " + "; ".join(
            suggest(name, VESSEL_FIELDS) for name in unknown))
    missing = [name for name, required in VESSEL_FIELDS.items()
               if required and name not in document]
    if missing:
        raise ParameterError(f"{where}: missing field(s): {', '.join(missing)}")
    units = document["units"]
    if units not in UNITS:
        raise ParameterError(f"{where}: units must be one of {', '.join(UNITS)}, got {units!r}")
    kind = document.get("model", "paper")
    if kind not in VESSEL_KINDS:
        raise ParameterError(f"{where}: model must be one of {', '.join(VESSEL_KINDS)}, "
                             f"got {kind!r}")
    coriolis = document.get("coriolis", kind == "fossen")
    if not isinstance(coriolis, bool):
        raise ParameterError(f"{where}: coriolis must be true or false, got {coriolis!r}")
    quadratic = document.get("quadratic_damping", {})
    if not isinstance(quadratic, dict):
        raise ParameterError(f"{where}: quadratic_damping must be a mapping of Fossen's "
                             f"names to numbers, got {quadratic!r}")
    bad = sorted(set(map(str, quadratic)) - set(CYBERSHIP2_QUADRATIC))
    if bad:
        raise ParameterError(f"{where}: quadratic_damping: unknown coefficient(s): " + "; ".join(
            suggest(name, CYBERSHIP2_QUADRATIC) for name in bad))
    if kind == "paper" and (coriolis or any(quadratic.values())):
        raise ParameterError(f"{where}: coriolis and quadratic_damping need model: fossen, "
                             f"got model: paper")
    quadratic = {name: _number(where, f"quadratic_damping.{name}", value)
                 for name, value in quadratic.items()}
    tau_max = document.get("tau_max", [math.inf] * 3)
    if not isinstance(tau_max, list) or len(tau_max) != 3:
        raise ParameterError(f"{where}: tau_max must be 3 numbers [X (N), Y (N), N (N m)], "
                             f"got {tau_max!r}")
    tau_max = tuple(_number(where, f"tau_max[{i}]", x, positive=True, allow_inf=True)
                    for i, x in enumerate(tau_max))
    name = document["name"]
    if not isinstance(name, str) or not name.strip():
        raise ParameterError(f"{where}: name must be a non-empty string, got {name!r}")
    description = VesselDescription(
        name=name, units=units,
        mass=_number(where, "mass", document["mass"], positive=True),
        length=_number(where, "length", document["length"], positive=True),
        beam=None if "beam" not in document else _number(
            where, "beam", document["beam"], positive=True),
        M=_inertia(where, _matrix(where, "M", document["M"])),
        D=_damping(where, _matrix(where, "D", document["D"])),
        kind=kind, coriolis=coriolis, quadratic=quadratic, tau_max=tau_max, source=where)
    description.model()          # what the core refuses (FossenModel's M[0, 1] = 0, ...)
    return description


def load_vessel(name_or_path):
    """
    Read a vessel description: a preset by name (``supply``) or a YAML file's path.

    Returns
    -------
    VesselDescription

    Raises
    ------
    ParameterError
        Naming the file and the field; or that no such file exists.

    """
    import yaml

    try:
        path = resolve_config(name_or_path, subfolder="vessels")
    except FileNotFoundError as exc:
        raise ParameterError(f"{name_or_path!r} is neither a preset ({', '.join(PRESETS)}) "
                             f"nor a file: {exc}") from exc
    try:
        with open(path, encoding="utf-8") as stream:
            document = yaml.safe_load(stream)
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f"{path}: cannot read a vessel description: {exc}") from exc
    return vessel_from_mapping(document, where=path)
