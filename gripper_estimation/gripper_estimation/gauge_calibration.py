"""Gauge calibration from data: each gauge's sensitivity to the contact load, fitted to
recordings with known loads, as the report's Fig. 4 bench did. ROS-free.

Why a sensitivity and not the report's constants. Eqs 4.34-4.44 (SPEC §6) make every gauge
reading an offset plus a linear combination of six products of one finger's own-frame load::

    phi = (1, F_z, F_z d_y, F_z d_x, F_y, F_x, F_x d_y)

(e.g. eps_upper = F_z d_y / S + F_z d12 / S + (1/A + d_z/S) F_y). What makes a real finger
differ from the report - gauges a fraction of a millimetre off their stations or a degree off
their angle, gauge factors and transverse sensitivities that spread, the 45-degree gauge's
Poisson pickup, a section and moduli within tolerance, a bridge's zero - changes the
*coefficients*, not this form. So the calibration fits, per gauge, the seven coefficients
c_k of ``eps_k = c_k . phi(own load of its finger)`` by least squares over the recordings,
with their standard deviations, and refuses

- a data set that does not excite every product (the design matrix of a finger is rank
  deficient or too badly conditioned: say which products are confounded), and
- a fit whose residual is too large for the stated noise (a load recorded wrong, a gauge
  that is broken, a load the form lacks: say which gauge).

The result, :class:`GaugeSensitivity`, is written to a file the estimator loads
(``calibration_file``) and predicts the eight strains of any load (:meth:`strains`), the
calibrated forward model of the inverse.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import nnls

from gripper_description.description import GAUGE_COUNT, BeamParams

FEATURE_NAMES = ('offset', 'F_z', 'F_z d_y', 'F_z d_x', 'F_y', 'F_x', 'F_x d_y')
FEATURE_COUNT = len(FEATURE_NAMES)
GAUGES_PER_FINGER = GAUGE_COUNT // 2
FILE_FORMAT = 'gripper-gauge-sensitivity-2'
# Format 1 had no model-error split: its residual is read as a constant model error.
OLD_FILE_FORMAT = 'gripper-gauge-sensitivity-1'
# A finger's design matrix (columns scaled to unit norm) with a condition number above this
# does not tell its products apart: 1e4 is where 1 % of noise moves a coefficient by 100 %.
MAX_CONDITION = 1.0e4
# Reweighted fits of the model error's two parts (the first unweighted).
MODEL_ERROR_REWEIGHTINGS = 4


class CalibrationRefused(ValueError):
    """The data set cannot calibrate the gauges; the message says why and what to record."""


def features(force_n, location_m) -> np.ndarray:
    """phi (..., 7) of one finger's own-frame load ``force_n`` (..., 3) at ``location_m``
    (..., 2) = (d_x, d_y), d_y from the finger's lower front gauge."""
    force = np.asarray(force_n, dtype=float)
    location = np.asarray(location_m, dtype=float)
    fx, fy, fz = force[..., 0], force[..., 1], force[..., 2]
    dx, dy = location[..., 0], location[..., 1]
    return np.stack([np.ones_like(fz), fz, fz * dy, fz * dx, fy, fx, fx * dy], axis=-1)


@dataclass(frozen=True)
class GaugeSensitivity:
    """Each gauge's reading as ``coefficients[k] . phi(own load of its finger)``.

    ``coefficients`` and ``stddev`` are (8, 7), gauges 1-8 by the products of
    :data:`FEATURE_NAMES`; ``residual_rms`` (8,) is the fit's residual per gauge (strain);
    ``samples`` how many recordings it rests on (0 for a nominal model). The residual less the
    recordings' noise is the model error, what the bilinear form misses (a contact patch, the
    bridge's nonlinearity, a coefficient's error): ``model_error_strain`` (8,) its part that
    does not depend on the load, ``model_error_per_n`` (8,) its part proportional to the
    magnitude of the finger's load (strain per N), so that a light touch is not judged with
    the error of a 25 N load (:meth:`model_variance`).
    """

    coefficients: np.ndarray
    stddev: np.ndarray
    residual_rms: np.ndarray
    samples: int
    model_error_strain: np.ndarray = field(default_factory=lambda: np.zeros(GAUGE_COUNT))
    model_error_per_n: np.ndarray = field(default_factory=lambda: np.zeros(GAUGE_COUNT))

    def model_variance(self, load_n: float) -> np.ndarray:
        """Each gauge's model-error variance (8,) under a load of magnitude ``load_n`` (N)
        on each finger."""
        return np.square(self.model_error_strain) + np.square(self.model_error_per_n * load_n)

    def strains(self, forces_n, locations_m) -> np.ndarray:
        """The eight strains (..., 8) of each finger's own-frame force (..., 2, 3) at its
        location (..., 2, 2)."""
        forces = np.asarray(forces_n, dtype=float)
        locations = np.asarray(locations_m, dtype=float)
        out = []
        for finger in range(2):
            phi = features(forces[..., finger, :], locations[..., finger, :])
            block = self.coefficients[GAUGES_PER_FINGER * finger:GAUGES_PER_FINGER * (finger + 1)]
            out.append(phi @ block.T)
        return np.concatenate(out, axis=-1)

    @property
    def offsets(self) -> np.ndarray:
        """What each gauge reads unloaded (the fitted zero), strain."""
        return self.coefficients[:, 0].copy()

    @classmethod
    def nominal(cls, beam: BeamParams) -> GaugeSensitivity:
        """The report's coefficients (SPEC §6 with its sign ruling), zero offsets."""
        a, b = beam.width_m, beam.depth_m
        e, g, dz = beam.youngs_modulus_pa, beam.shear_modulus_pa, beam.contact_plane_offset_m
        s_mod, a_mod = b * a * a * e / 6.0, a * b * e
        t_mod, q_mod = 0.235 * b * a * a * g, 2.0 * a * b * g / 3.0
        c = 1.0 / a_mod + dz / s_mod
        d12, d13, d14 = beam.gauge_spacing_12_m, beam.gauge_spacing_13_m, beam.gauge_spacing_14_m
        rows = []
        for mirror in (1.0, -1.0):
            # offset, F_z, F_z d_y, F_z d_x, F_y, F_x, F_x d_y
            rows += [[0.0, 0.0, 1.0 / s_mod, 0.0, c, 0.0, 0.0],
                     [0.0, d12 / s_mod, 1.0 / s_mod, 0.0, c, 0.0, 0.0],
                     [0.0, 0.5 * d13 / s_mod, 0.5 / s_mod, -0.5 * mirror / t_mod, 0.5 * c,
                      -0.5 * mirror * (1.0 / q_mod + dz / t_mod), 0.0],
                     [0.0, 0.0, 0.0, 0.0, 1.0 / a_mod, mirror * d14 / s_mod, mirror / s_mod]]
        coefficients = np.array(rows)
        return cls(coefficients, np.zeros_like(coefficients), np.zeros(GAUGE_COUNT), 0)

    # file ---------------------------------------------------------------------------------
    def save(self, path: str | pathlib.Path) -> None:
        np.savez(path, format=FILE_FORMAT, features=np.array(FEATURE_NAMES),
                 coefficients=self.coefficients, stddev=self.stddev,
                 residual_rms=self.residual_rms, samples=self.samples,
                 model_error_strain=self.model_error_strain,
                 model_error_per_n=self.model_error_per_n)

    @classmethod
    def load(cls, path: str | pathlib.Path) -> GaugeSensitivity:
        """Read a file written by :meth:`save`; ValueError naming what is wrong with it."""
        try:
            with np.load(path, allow_pickle=False) as data:
                file_format = str(data['format'])
                fields = {name: np.array(data[name], dtype=float) for name in data.files
                          if name not in ('format', 'features')}
        except (OSError, KeyError, ValueError) as error:  # missing, not .npz, no format
            raise ValueError(f'{path}: not a gauge calibration file ({error})') from error
        if file_format not in (FILE_FORMAT, OLD_FILE_FORMAT):
            raise ValueError(f'{path}: format {file_format}, expected {FILE_FORMAT}')
        if file_format == OLD_FILE_FORMAT and 'residual_rms' in fields:
            fields['model_error_strain'] = fields['residual_rms']
            fields['model_error_per_n'] = np.zeros_like(fields['residual_rms'])
        names = ('coefficients', 'stddev', 'residual_rms', 'samples', 'model_error_strain',
                 'model_error_per_n')
        missing = [name for name in names if name not in fields]
        if missing:
            raise ValueError(f'{path}: not a gauge calibration file (no {", ".join(missing)})')
        sensitivity = cls(fields['coefficients'], fields['stddev'], fields['residual_rms'],
                          int(fields['samples']), fields['model_error_strain'],
                          fields['model_error_per_n'])
        shape = (GAUGE_COUNT, FEATURE_COUNT)
        if sensitivity.coefficients.shape != shape or sensitivity.stddev.shape != shape:
            raise ValueError(f'{path}: coefficients must be {shape}, got '
                             f'{sensitivity.coefficients.shape}')
        if not np.all(np.isfinite(sensitivity.coefficients)):
            raise ValueError(f'{path}: coefficients must be finite')
        for name in ('residual_rms', 'model_error_strain', 'model_error_per_n'):
            values = getattr(sensitivity, name)
            if values.shape != (GAUGE_COUNT,) or not np.all(np.isfinite(values) & (values >= 0)):
                raise ValueError(f'{path}: {name} must be {GAUGE_COUNT} finite values >= 0')
        return sensitivity


def _design_check(finger: int, phi: np.ndarray) -> None:
    """Refuse a finger's design matrix that does not excite every product, saying which."""
    norms = np.linalg.norm(phi, axis=0)
    silent = [FEATURE_NAMES[j] for j in np.flatnonzero(norms == 0.0)]
    if silent:
        raise CalibrationRefused(
            f'finger {finger + 1}: the recordings never excite {", ".join(silent)}: load it '
            'with tangential forces and at points spread over the face (d_x and d_y)')
    scaled = phi / norms
    _, singular, vt = np.linalg.svd(scaled, full_matrices=False)
    condition = singular[0] / singular[-1] if singular[-1] > 0.0 else np.inf
    if condition > MAX_CONDITION:
        weak = np.argsort(-np.abs(vt[-1]))[:2]
        raise CalibrationRefused(
            f'finger {finger + 1}: the recordings cannot tell {FEATURE_NAMES[weak[0]]} from '
            f'{FEATURE_NAMES[weak[1]]} (condition {condition:.3g} > {MAX_CONDITION:g}): vary '
            'them independently (other forces at other points)')


def _model_error(residual, load_n, noise_strain: float) -> tuple[np.ndarray, np.ndarray]:
    """The model error's constant part b and per-newton part a of each gauge (columns of
    ``residual``, (n, gauges), dof-corrected) from the fit's squared residuals:
    E[r^2] = v = noise^2 + b^2 + (a |F|)^2, with ``load_n`` (n,) the magnitude of each
    recording's load on that finger, by non-negative least squares over the recordings,
    reweighted (a squared gaussian residual has standard deviation sqrt(2) v, so each row is
    weighted 1 / v at the previous estimate)."""
    design = np.column_stack([np.ones_like(load_n), np.square(load_n)])
    constant, per_n = np.empty(residual.shape[1]), np.empty(residual.shape[1])
    for g in range(residual.shape[1]):
        excess = np.square(residual[:, g]) - noise_strain ** 2
        weight = np.ones_like(load_n)
        for _ in range(MODEL_ERROR_REWEIGHTINGS):
            (b2, a2), _ = nnls(design * weight[:, None], excess * weight)
            weight = 1.0 / (noise_strain ** 2 + design @ (b2, a2))
        constant[g], per_n[g] = np.sqrt(b2), np.sqrt(a2)
    return constant, per_n


def fit_sensitivity(forces_n, locations_m, strains, noise_strain: float,
                    max_residual_factor: float = 3.0) -> GaugeSensitivity:
    """Fit each gauge's coefficients to recordings with known loads.

    ``forces_n`` (n, 2, 3) each finger's own-frame load, ``locations_m`` (n, 2, 2) its point,
    ``strains`` (n, 8) the readings (each an average of several samples is best);
    ``noise_strain`` the noise of one reading as recorded. Refuses (CalibrationRefused) a set
    that does not excite every product or whose residual exceeds ``max_residual_factor`` times
    the noise; the coefficients' stddev come from the residual and the design.
    """
    forces = np.asarray(forces_n, dtype=float)
    locations = np.asarray(locations_m, dtype=float)
    eps = np.asarray(strains, dtype=float)
    n = eps.shape[0]
    if forces.shape != (n, 2, 3) or locations.shape != (n, 2, 2) or eps.shape != (n, GAUGE_COUNT):
        raise CalibrationRefused(
            f'shapes: forces {forces.shape}, locations {locations.shape}, strains {eps.shape}; '
            f'expected (n, 2, 3), (n, 2, 2), (n, {GAUGE_COUNT})')
    if not (np.all(np.isfinite(forces)) and np.all(np.isfinite(locations))
            and np.all(np.isfinite(eps))):
        raise CalibrationRefused('the recordings contain NaN or infinite values')
    if n < 2 * FEATURE_COUNT:
        raise CalibrationRefused(f'{n} recordings; at least {2 * FEATURE_COUNT} are needed')
    if not (np.isfinite(noise_strain) and noise_strain > 0.0):
        raise CalibrationRefused(f'noise_strain must be finite and > 0, got {noise_strain}')
    coefficients = np.empty((GAUGE_COUNT, FEATURE_COUNT))
    stddev = np.empty_like(coefficients)
    residual_rms = np.empty(GAUGE_COUNT)
    constant, per_n = np.empty(GAUGE_COUNT), np.empty(GAUGE_COUNT)
    for finger in range(2):
        phi = features(forces[:, finger, :], locations[:, finger, :])
        _design_check(finger, phi)
        gauges = slice(GAUGES_PER_FINGER * finger, GAUGES_PER_FINGER * (finger + 1))
        solution, *_ = np.linalg.lstsq(phi, eps[:, gauges], rcond=None)
        residual = eps[:, gauges] - phi @ solution
        dof = n - FEATURE_COUNT
        rms = np.sqrt(np.sum(residual ** 2, axis=0) / dof)
        inverse = np.linalg.inv(phi.T @ phi)
        coefficients[gauges] = solution.T
        stddev[gauges] = rms[:, None] * np.sqrt(np.diag(inverse))[None, :]
        residual_rms[gauges] = rms
        constant[gauges], per_n[gauges] = _model_error(
            residual * np.sqrt(n / dof), np.linalg.norm(forces[:, finger, :], axis=1),
            noise_strain)
    worst = int(np.argmax(residual_rms))
    if residual_rms[worst] > max_residual_factor * noise_strain:
        raise CalibrationRefused(
            f'gauge {worst + 1}: residual {residual_rms[worst] * 1e6:.2f} uE RMS is more than '
            f'{max_residual_factor:g} x the stated noise {noise_strain * 1e6:.2f} uE: a load '
            'recorded wrong, a damaged gauge or a load the model lacks')
    return GaugeSensitivity(coefficients, stddev, residual_rms, n, constant, per_n)


def calibrate_recording(recording_path, out_path, beam: BeamParams) -> str:
    """Fit a bench recording (.npz with ``forces_n``, ``locations_m``, ``strains``,
    ``noise_strain``, e.g. from gripper_sim.calibration_bench) and write the calibration file;
    returns the report. CalibrationRefused or ValueError with the reason otherwise."""
    try:
        with np.load(recording_path, allow_pickle=False) as data:
            arrays = {name: np.array(data[name], dtype=float)
                      for name in ('forces_n', 'locations_m', 'strains', 'noise_strain')}
    except (OSError, KeyError) as error:
        raise ValueError(f'{recording_path}: not a bench recording ({error})') from error
    fitted = fit_sensitivity(arrays['forces_n'], arrays['locations_m'], arrays['strains'],
                             float(arrays['noise_strain']))
    fitted.save(out_path)
    return report(fitted, GaugeSensitivity.nominal(beam)) + f'\nwritten: {out_path}'


def report(fitted: GaugeSensitivity, nominal: GaugeSensitivity) -> str:
    """Each gauge's coefficients with their 1-sigma next to the report's nominal values."""
    lines = [f'gauge sensitivity from {fitted.samples} recordings (value +- 1 sigma '
             '[nominal]; strain per N, per N m; offsets in uE):']
    for k in range(GAUGE_COUNT):
        terms = [f'offset {fitted.coefficients[k, 0] * 1e6:+.2f}+-{fitted.stddev[k, 0] * 1e6:.2f}']
        for j in range(1, FEATURE_COUNT):
            value, sigma, base = (fitted.coefficients[k, j], fitted.stddev[k, j],
                                  nominal.coefficients[k, j])
            if value == 0.0 and base == 0.0:
                continue
            terms.append(f'{FEATURE_NAMES[j]} {value:.4g}+-{sigma:.2g} [{base:.4g}]')
        lines.append(f'  gauge {k + 1}: ' + ', '.join(terms)
                     + f'; residual {fitted.residual_rms[k] * 1e6:.3f} uE (model error '
                     f'{fitted.model_error_strain[k] * 1e6:.3f} uE + '
                     f'{fitted.model_error_per_n[k] * 1e6:.4f} uE/N beyond the noise)')
    return '\n'.join(lines)
