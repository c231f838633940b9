"""Modal analysis of a torsional network: eigenfrequencies, mode shapes, modal mass and stiffness,
sensitivity coefficients and mode labels (paper eq. (8), (11)-(13), (20), (21)).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.modal.energy import energy_fractions
from drivetrain.modal.labels import mode_labels
from drivetrain.modal.solve import check_precision, eigh_generalized
from drivetrain.network import Network
from drivetrain.results import DatasetResult, split_state

if TYPE_CHECKING:
    import xarray as xr

    from drivetrain.vehicles import Vehicle

__all__ = ["ModalResult", "ModalSweep", "modal_analysis", "modal_sweep", "resolve_system"]


def resolve_system(
    system: Network | Vehicle, gear: int | None, simplified: bool = True
) -> tuple[Network, dict[str, str], dict[str, Any]]:
    """The network to analyse, its element groups and descriptive attributes.

    A :class:`~drivetrain.vehicles.Vehicle` needs a ``gear``; by default its simplified chain
    (paper §4.1) is analysed, otherwise the full network without damping (rims free).
    """
    if isinstance(system, Network):
        return system, {}, {}
    if gear is None:
        raise TypeError("a vehicle needs a gear for the modal analysis")
    system.check_gear(gear)
    network = system.simplified(gear) if simplified else system.undamped(gear)
    attrs = {
        "vehicle": system.name,
        "gear": int(gear),
        "model": "simplified chain (paper §4.1)" if simplified else "free network, undamped",
        "modifications": "; ".join(system.applied),
    }
    return network, system.groups(), attrs


class ModalResult(DatasetResult):
    """Modes of one network.

    Elastic modes are numbered 1..n (coordinate ``mode``); rigid-body modes of a free network
    (their number comes from the topology, :attr:`Network.rigid_body_modes`) are not numbered:
    they are counted in the attribute ``rigid_body_modes`` and their shapes are the variable
    ``rigid_shape`` (dof, rigid).

    Variables of :attr:`dataset` (coordinates ``mode`` 1..n, ``dof``, ``spring``, ``inertia``):

    ``frequency`` [Hz], ``omega2`` [rad^2/s^2], ``shape`` (mass-normalised, ``v^T M v = 1``),
    ``shape_max`` (largest entry 1), ``modal_mass`` eq. (12) and ``modal_stiffness`` eq. (11) of the
    max-normalised shapes, ``phi`` eq. (20) (spring, mode), ``kappa`` eq. (21) (inertia, mode) and
    ``label``. The dataset and the labels are built on first use; the numbers behind the
    accessors (:attr:`frequencies_hz`, :attr:`phi`, ...) are plain arrays. A saved result keeps
    the network and the label groups as JSON attributes; :meth:`from_dataset` rebuilds it.

    Parameters
    ----------
    network
        The network whose modes these are.
    omega2
        Squared circular eigenfrequencies of the elastic modes, ascending [rad^2/s^2].
    shapes
        Mass-normalised elastic mode shapes (dof, mode).
    phi, kappa
        Energy sensitivities eq. (20) (spring, mode) and eq. (21) (inertia, mode) [1].
    groups
        Element name -> group title, for the mode labels.
    attrs
        Descriptive attributes (vehicle, gear, ...).
    rigid_shapes
        Shapes of the rigid-body modes (dof, rigid); default none.
    """

    _state_attrs = ("network", "_groups")

    def __init__(
        self,
        network: Network,
        omega2: np.ndarray,
        shapes: np.ndarray,
        phi: np.ndarray,
        kappa: np.ndarray,
        *,
        groups: Mapping[str, str] | None = None,
        attrs: Mapping[str, Any] | None = None,
        rigid_shapes: np.ndarray | None = None,
    ) -> None:
        # no DatasetResult.__init__: the dataset is a lazily built property
        self.network = network
        self.omega2 = omega2
        self.shapes = shapes
        self._phi = phi
        self._kappa = kappa
        self._groups = dict(groups or {})
        self.attrs = dict(attrs or {})
        self.rigid_shapes = (np.zeros((network.n_dofs, 0)) if rigid_shapes is None
                             else rigid_shapes)
        self.frequencies_hz = np.sqrt(omega2) / (2.0 * math.pi)
        """Eigenfrequencies of the elastic modes [Hz], ascending."""

    @classmethod
    def from_dataset(cls, dataset: xr.Dataset) -> ModalResult:
        """The modal result saved as ``dataset`` (the network and groups from its attributes)."""
        data, state = split_state(dataset)
        attrs = {k: v.item() if isinstance(v, np.generic) else v
                 for k, v in data.attrs.items() if k != "rigid_body_modes"}
        rigid = data["rigid_shape"].values if "rigid_shape" in data else None
        return cls(state["network"], data["omega2"].values, data["shape"].values,
                   data["phi"].values, data["kappa"].values, groups=state["groups"],
                   attrs=attrs, rigid_shapes=rigid)

    @property
    def rigid_body_modes(self) -> int:
        """Number of rigid-body modes (0 Hz, not numbered), from the topology."""
        return int(self.rigid_shapes.shape[1])

    @cached_property
    def shape_max(self) -> np.ndarray:
        """Mode shapes with their largest entry 1, shape ``(n_dofs, n_modes)``."""
        return self.shapes / np.max(np.abs(self.shapes), axis=0, keepdims=True)

    @cached_property
    def modal_mass(self) -> np.ndarray:
        """Modal inertia of the max-normalised shapes, paper eq. (12) [kg*m^2]."""
        x = self.shape_max
        return np.einsum("im,ij,jm->m", x, self.network.mass_matrix(), x)

    @cached_property
    def modal_stiffness(self) -> np.ndarray:
        """Modal stiffness of the max-normalised shapes, paper eq. (11) [N*m/rad]."""
        x = self.shape_max
        return np.einsum("im,ij,jm->m", x, self.network.stiffness_matrix(), x)

    @cached_property
    def dataset(self) -> xr.Dataset:  # type: ignore[override]
        import xarray as xr

        network = self.network
        n = len(self.omega2)
        data: dict[str, Any] = {
            "frequency": ("mode", self.frequencies_hz,
                          {"units": "Hz", "long_name": "eigenfrequency"}),
            "omega2": ("mode", self.omega2,
                       {"units": "rad^2/s^2", "long_name": "eigenvalue w^2"}),
            "shape": (("dof", "mode"), self.shapes,
                      {"units": "1/sqrt(kg*m^2)", "long_name": "mass-normalised mode shape"}),
            "shape_max": (("dof", "mode"), self.shape_max,
                          {"units": "1", "long_name": "max-normalised mode shape"}),
            "modal_mass": ("mode", self.modal_mass,
                           {"units": "kg*m^2", "long_name": "modal inertia, eq. (12)"}),
            "modal_stiffness": ("mode", self.modal_stiffness,
                                {"units": "N*m/rad", "long_name": "modal stiffness, eq. (11)"}),
            "phi": (("spring", "mode"), self._phi,
                    {"units": "1", "long_name": "stiffness sensitivity coefficient, eq. (20)"}),
            "kappa": (("inertia", "mode"), self._kappa,
                      {"units": "1", "long_name": "inertia sensitivity coefficient, eq. (21)"}),
            "label": ("mode", np.array(self.labels, dtype=object), {"long_name": "mode label"}),
        }
        if self.rigid_body_modes:
            data["rigid_shape"] = (("dof", "rigid"), self.rigid_shapes,
                                   {"units": "1/sqrt(kg*m^2)",
                                    "long_name": "rigid-body mode (0 Hz, not numbered)"})
        return xr.Dataset(
            data,
            coords={
                "mode": np.arange(1, n + 1),
                "dof": list(network.dofs),
                "spring": list(network.spring_names),
                "inertia": list(network.inertia_names),
            },
            attrs={**self.attrs, "rigid_body_modes": self.rigid_body_modes},
        )

    # -- access ---------------------------------------------------------------------------------
    @cached_property
    def labels(self) -> list[str]:
        """A readable label per mode (:func:`drivetrain.modal.labels.mode_labels`)."""
        return mode_labels(self.frequencies_hz, self._phi, self._kappa,
                           self.network.spring_names, self.network.inertia_names, self._groups)

    @property
    def phi(self) -> np.ndarray:
        """Stiffness coefficients, shape ``(n_springs, n_modes)``."""
        return self._phi

    @property
    def kappa(self) -> np.ndarray:
        """Inertia coefficients, shape ``(n_inertias, n_modes)``."""
        return self._kappa

    def mode_index(self, mode: int | str) -> int:
        """0-based index of a mode given by 1-based number or by its label.

        A label that equals one mode's label exactly (ignoring case) selects it; otherwise a
        part of a label must match exactly one mode."""
        n = len(self.frequencies_hz)
        if isinstance(mode, int | np.integer):
            if not 1 <= mode <= n:
                raise ValueError(f"mode {mode} does not exist: modes are 1..{n}")
            return int(mode) - 1
        wanted = str(mode).strip().lower()
        exact = [i for i, label in enumerate(self.labels) if label.lower() == wanted]
        if len(exact) == 1:
            return exact[0]
        matches = [i for i, label in enumerate(self.labels) if wanted in label.lower()]
        if len(matches) != 1:
            found = "no mode" if not matches else f"{len(matches)} modes"
            raise ValueError(f"{found} labelled like {mode!r}; labels: {self.labels}")
        return matches[0]

    def sensitivities(self, mode: int | str) -> dict[str, float]:
        """``phi`` of every spring and ``kappa`` of every inertia for one mode, by element name."""
        i = self.mode_index(mode)
        out = {k: float(v) for k, v in zip(self.network.spring_names, self.phi[:, i],
                                           strict=True)}
        out |= {k: float(v) for k, v in zip(self.network.inertia_names, self.kappa[:, i],
                                            strict=True)}
        return out

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary: ``frequencies_hz`` and ``modes`` with label, phi and kappa."""
        springs = list(self.network.spring_names)
        inertias = list(self.network.inertia_names)
        modes = []
        for i, f in enumerate(self.frequencies_hz):
            modes.append({
                "mode": i + 1,
                "frequency_hz": float(f),
                "label": self.labels[i],
                "modal_mass": float(self.modal_mass[i]),
                "modal_stiffness": float(self.modal_stiffness[i]),
                "phi": dict(zip(springs, map(float, self.phi[:, i]), strict=True)),
                "kappa": dict(zip(inertias, map(float, self.kappa[:, i]), strict=True)),
            })
        return {
            **self.attrs,
            "rigid_body_modes": self.rigid_body_modes,
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "modes": modes,
        }

    def table(self) -> Any:
        """Frequencies, modal mass and stiffness and labels as a :class:`pandas.DataFrame`."""
        return self.dataset[["frequency", "modal_mass", "modal_stiffness", "label"]].to_dataframe()

    def summary(self) -> list[str]:
        attrs = self.attrs
        head = ", ".join(f"{k}={attrs[k]}" for k in ("vehicle", "gear") if k in attrs)
        lines = [head] if head else []
        if self.rigid_body_modes:
            lines.append(f"{self.rigid_body_modes} rigid-body mode(s) at 0 Hz (free network, "
                         "not numbered)")
        for i, f in enumerate(self.frequencies_hz):
            lines.append(f"mode {i + 1}: {f:10.3f} Hz  {self.labels[i]}")
        return lines

    def plot(self, modes: Any = None, ax: Any = None) -> Any:
        """Max-normalised mode shapes over the coordinates; returns the matplotlib figure."""
        from drivetrain.plotting.style import figure_axes

        selected = range(len(self.frequencies_hz)) if modes is None else [
            self.mode_index(m) for m in modes]
        fig, ax = figure_axes(ax)
        dofs = list(self.network.dofs)
        shape = self.shape_max
        for i in selected:
            ax.plot(dofs, shape[:, i], marker="o",
                    label=f"{self.frequencies_hz[i]:.2f} Hz {self.labels[i]}")
        ax.axhline(0.0, color="0.6", linewidth=0.8)
        ax.set_xlabel("degree of freedom")
        ax.set_ylabel("mode shape (max-normalised)")
        ax.legend(fontsize="small")
        return fig


def modal_analysis(
    system: Network | Vehicle,
    gear: int | None = None,
    *,
    simplified: bool = True,
    groups: Mapping[str, str] | None = None,
) -> ModalResult:
    """Modes and sensitivity coefficients of a network or of a vehicle in a gear.

    Parameters
    ----------
    system
        A :class:`~drivetrain.network.Network`, or a :class:`~drivetrain.vehicles.Vehicle`
        (then ``gear`` is required and the simplified chain of paper §4.1 is analysed).
    gear
        Engaged gear, 1-based.
    simplified
        For a vehicle: analyse the simplified chain (default) or the full undamped network.
    groups
        Element name -> group name for the mode labels (default: from the vehicle file).

    Returns
    -------
    ModalResult
        The elastic modes, numbered from 1; rigid-body modes (counted from the topology, never
        from small eigenvalues) are kept apart.

    Raises
    ------
    PrecisionError
        If double precision cannot resolve the lowest elastic mode (largest to smallest elastic
        ``w^2`` beyond :data:`drivetrain.modal.solve.MAX_CONDITION`).

    Examples
    --------
    >>> from drivetrain.network import Network, Inertia, Spring
    >>> net = Network([Inertia("j1", 1.0), Spring("c1", "j1", "ground", (2 * 3.14159265) ** 2)])
    >>> round(float(modal_analysis(net).frequencies_hz[0]), 6)
    1.0
    """
    network, default_groups, attrs = resolve_system(system, gear, simplified)
    groups = dict(default_groups if groups is None else groups)
    rigid = network.rigid_body_modes  # from the topology, paper eq. (8) has w = 0 for these
    mass = network.mass_diagonal() if network.has_diagonal_mass else network.mass_matrix()
    omega2, shapes = eigh_generalized(network.stiffness_matrix(), mass, rigid)
    omega2, rigid_shapes, shapes = omega2[rigid:], shapes[:, :rigid], shapes[:, rigid:]
    phi, kappa = energy_fractions(network.twist_map, network.inertia_map, network.stiffness,
                                  network.inertia, omega2, shapes)
    return ModalResult(network, omega2, shapes, phi, kappa, groups=groups, attrs=attrs,
                       rigid_shapes=rigid_shapes)


class ModalSweep(DatasetResult):
    """Modes of many variants of one network (a sweep or a random sample).

    Variables (coordinate ``variant`` first): ``frequency`` (variant, mode), ``shape``
    (variant, dof, mode), and with sensitivities ``phi`` (variant, spring, mode), ``kappa``
    (variant, inertia, mode). As in :class:`ModalResult`, only elastic modes are numbered; the
    attribute ``rigid_body_modes`` counts the others (from the topology). A saved sweep keeps the
    network as a JSON attribute.

    Parameters
    ----------
    dataset
        The variables above.
    network
        The nominal network of the variants.
    """

    _state_attrs = ("network",)

    def __init__(self, dataset: xr.Dataset, network: Network) -> None:
        super().__init__(dataset)
        self.network = network

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.dataset["frequency"].values

    def tracked(self) -> ModalSweep:
        """A copy with the modes re-ordered along ``variant`` by MAC tracking
        (:func:`drivetrain.modal.tracking.track_modes`), so that a mode keeps its identity
        through crossings and veering; ``mac`` holds the tracking quality."""
        import xarray as xr

        from drivetrain.modal.tracking import track_modes

        shapes = self.dataset["shape"].values
        mass = self.dataset["mass"].values
        order, quality = track_modes(shapes, mass)
        data: dict[Hashable, Any] = {}
        for name, var in self.dataset.data_vars.items():
            if "mode" in var.dims:  # mode is always the last axis
                index = order.reshape(order.shape[0], *([1] * (var.ndim - 2)), order.shape[1])
                data[name] = (var.dims, np.take_along_axis(var.values, index, axis=-1), var.attrs)
            else:
                data[name] = var
        data["mac"] = (("variant", "mode"), quality, {"units": "1", "long_name": "MAC to previous"})
        return ModalSweep(xr.Dataset(data, coords=self.dataset.coords,
                                     attrs={**self.dataset.attrs, "tracked": 1}), self.network)

    def summary(self) -> list[str]:
        f = self.frequencies_hz
        lines = [f"{f.shape[0]} variants, {f.shape[1]} modes"]
        for i in range(f.shape[1]):
            lines.append(f"mode {i + 1}: {np.min(f[:, i]):.3f} .. {np.max(f[:, i]):.3f} Hz")
        return lines

    def plot(self, x: np.ndarray | None = None, ax: Any = None) -> Any:
        """Frequencies of every mode against the variant index (or ``x``)."""
        from drivetrain.plotting.style import figure_axes

        fig, ax = figure_axes(ax)
        xs = np.arange(self.frequencies_hz.shape[0]) if x is None else np.asarray(x)
        for i in range(self.frequencies_hz.shape[1]):
            ax.plot(xs, self.frequencies_hz[:, i], label=f"mode {i + 1}")
        ax.set_xlabel("variant")
        ax.set_ylabel("frequency [Hz]")
        ax.legend(fontsize="small")
        return fig


def modal_sweep(
    network: Network,
    stiffness: np.ndarray | None = None,
    inertia: np.ndarray | None = None,
    *,
    sensitivities: bool = True,
    backend: str = "numba",
) -> ModalSweep:
    """Modal analysis of many variants of ``network`` at once (vectorised).

    Parameters
    ----------
    network
        Gives the topology and the default values.
    stiffness
        Shape ``(N, n_springs)``; default: the network's values for every variant.
    inertia
        Shape ``(N, n_inertias)``; default: the network's values.
    sensitivities
        Also compute ``phi`` and ``kappa``.
    backend
        ``"numba"`` (compiled kernel, diagonal inertia matrices) or ``"numpy"`` (reference:
        batched LAPACK, any inertia matrix).
    """
    c, j = _batch_values(network, stiffness, inertia)
    rigid = network.rigid_body_modes
    if backend == "numba" and network.has_diagonal_mass:
        from drivetrain.modal._kernels import allocate_outputs, modal_batch_diagonal

        outputs = allocate_outputs(c.shape[0], c.shape[1], j.shape[1], network.n_dofs,
                                   sensitivities)
        modal_batch_diagonal(network.twist_map, network.inertia_map**2, c, j, rigid, *outputs)
        omega2, shapes, phi, kappa, converged = outputs
        if not np.all(converged):
            bad = int(np.flatnonzero(~converged)[0])
            check_precision(omega2[bad:bad + 1], rigid)  # overflow and the like: say so
            raise ArithmeticError(f"the eigen-solution of variant {bad} did not converge")
        check_precision(omega2, rigid)
        mass = j @ network.inertia_map**2
    elif backend in ("numba", "numpy"):
        if network.has_diagonal_mass:
            mass = j @ network.inertia_map**2
        else:
            mass = network.mass_matrix(j)
        omega2, shapes = eigh_generalized(network.stiffness_matrix(c), mass, rigid)
        if sensitivities:
            phi, kappa = energy_fractions(network.twist_map, network.inertia_map, c, j, omega2,
                                          shapes)
    else:
        raise ValueError(f"unknown backend {backend!r}: use 'numba' or 'numpy'")
    if rigid:  # rigid-body modes are not numbered
        omega2, shapes = omega2[:, rigid:], shapes[:, :, rigid:]
        if sensitivities:
            phi, kappa = phi[:, :, rigid:], kappa[:, :, rigid:]
    frequency = np.sqrt(omega2) / (2.0 * math.pi)
    n = omega2.shape[1]
    mass_dims = ("variant", "dof") if mass.ndim == 2 else ("variant", "dof", "dof2")
    data: dict[str, Any] = {
        "frequency": (("variant", "mode"), frequency, {"units": "Hz"}),
        "shape": (("variant", "dof", "mode"), shapes, {"units": "1/sqrt(kg*m^2)"}),
        "mass": (mass_dims, mass, {"units": "kg*m^2"}),
        "stiffness": (("variant", "spring"), c, {"units": "N*m/rad"}),
        "inertia_value": (("variant", "inertia"), j, {"units": "kg*m^2"}),
    }
    if sensitivities:
        data["phi"] = (("variant", "spring", "mode"), phi, {"units": "1"})
        data["kappa"] = (("variant", "inertia", "mode"), kappa, {"units": "1"})
    coords = {"variant": np.arange(c.shape[0]), "mode": np.arange(1, n + 1),
              "dof": list(network.dofs), "spring": list(network.spring_names),
              "inertia": list(network.inertia_names)}
    import xarray as xr

    return ModalSweep(xr.Dataset(data, coords=coords, attrs={"rigid_body_modes": rigid}),
                      network)


def _batch_values(
    network: Network, stiffness: np.ndarray | None, inertia: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    sizes = {np.shape(a)[0] for a in (stiffness, inertia) if a is not None}
    if len(sizes) > 1:
        raise ValueError(f"stiffness and inertia batches differ in length: {sorted(sizes)}")
    n_var = sizes.pop() if sizes else 1
    c = (np.broadcast_to(network.stiffness, (n_var, len(network.springs))) if stiffness is None
         else np.asarray(stiffness, dtype=float))
    j = (np.broadcast_to(network.inertia, (n_var, len(network.inertias))) if inertia is None
         else np.asarray(inertia, dtype=float))
    if c.shape != (n_var, len(network.springs)):
        raise ValueError(f"stiffness must have shape (N, {len(network.springs)}), got {c.shape}")
    if j.shape != (n_var, len(network.inertias)):
        raise ValueError(f"inertia must have shape (N, {len(network.inertias)}), got {j.shape}")
    if not (np.all(np.isfinite(c)) and np.all(c > 0)):
        raise ValueError("every stiffness must be finite and positive")
    if not (np.all(np.isfinite(j)) and np.all(j > 0)):
        raise ValueError("every inertia must be finite and positive")
    return np.ascontiguousarray(c), np.ascontiguousarray(j)
