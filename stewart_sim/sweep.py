# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Parameter sweeps of the closed loop: the spec, the runs, the executors, the results table.

A sweep is a spec (YAML, :func:`load_spec`; docs/sweeps.md) that names what every run fixes
(``fixed``), a full-factorial ``grid`` and/or ``random`` draws over any field: every preset field
of :data:`stewart_platform.schema.PRESET_FIELDS` (checked with its ``Param``: the same check as a
preset file) and the fields of :data:`SWEEP_FIELDS` (the law, its gain and the bulk modulus it
assumes, its on-line bulk-modulus identification, the payload, the plant's leg model, and the
pressure, length and velocity sensors' offset and noise). A run (:func:`run_point`, a pure
function of the spec and its point) builds the plant and the law and measures its ``probes``:

* ``stability``: from rest at the law's equilibrium (the setpoint trimmed so the law commands the
  null spool), a 2 um leg-space perturbation of every oil-spring mode
  (:func:`stewart_sim.experiments.gain_margin.mode_perturbation`), judged by the small-signal
  criterion of :mod:`stewart_sim.experiments.gain_margin` (``local``): the decay rate of the
  response's envelope [1/s] and ``stable`` (with identification, whose law moves its own
  equilibrium as the estimate settles: a negative rate and a last window below the
  perturbation);
* ``kv_limit``: the largest ``K_v`` with ``stability`` (geometric bisection from the linear
  analysis' prediction, to ``kv_resolution``); additive sensor noise is left out of this probe (it
  does not move a stability limit and would hide the perturbation), offsets are kept;
* ``x_sine``: the paper's 1 Hz, 0.05 m sine along x (:mod:`stewart_sim.experiments.x_sine`'s
  trajectory); the x error amplitude and RMS of the true pose, the mean leg error ``l_d - l``
  over the window (the static offset), the peak spool opening; with identification, the final
  bulk-modulus estimate.

The law (and the estimator of ``law.identify_bulk_modulus``) knows the run's preset, except the
bulk modulus it assumes (``law.bulk_modulus_pa`` or ``law.bulk_modulus_ratio``, default the
plant's) and the payload (the plant's alone). Sensor offsets and noise act on the measured
``leg_state`` the law sees (:class:`SensorModel`,
:class:`SensedLaw`; the plant is untouched), one independent normal draw per sample and leg,
seeded by the spec's ``seed`` and the run's index (a resumed run draws the same noise).

Executors (:func:`execute`): all local cores (a pool of worker processes; a worker that dies
loses only the run it had, which is retried up to ``retries`` times), or Dask's distributed
scheduler at an address (``tcp://host:port``; the scheduler reschedules the runs of a worker
that died, up to its ``allowed-failures``). Results go to a CSV table as each run completes
(:class:`ResultsTable`: one ``write`` per row); a sweep started again on the same directory
skips the runs already there.
"""

import csv
import hashlib
import io
import itertools
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import yaml

from stewart_control import analysis
from stewart_control.laws import LAW_NAMES, make_law
from stewart_platform.errors import InputError, ParameterError, PresetError, StewartError
from stewart_platform.preset import check_field, load_preset, platform_from_values
from stewart_platform.schema import FIELDS_BY_NAME, Param

#: Fields of a sweep beyond the preset's.
SWEEP_FIELDS = (
    Param('law', 'string', 'pressure_feedback', choices=LAW_NAMES,
          description='the leg control law (stewart_control.laws)'),
    Param('law.kv_per_s', 'float', None, '1/s', 0.0, 1e4, low_open=True,
          description='loop gain K_v = K_p K_q (K_q outside the lap at the static pressure); '
                      'default: the preset gain of the law'),
    Param('law.kp_per_m2', 'float', None, '1/m^2', 0.0, 1e6, low_open=True,
          description='position gain K_p (instead of law.kv_per_s)'),
    Param('law.bulk_modulus_pa', 'float', None, 'Pa', 0.0, 1e11, low_open=True,
          description="the bulk modulus the law assumes; default the plant's"),
    Param('law.bulk_modulus_ratio', 'float', None, '-', 0.0, 100.0, low_open=True,
          description="the law's bulk modulus over the plant's (instead of "
                      'law.bulk_modulus_pa)'),
    Param('law.identify_bulk_modulus', 'bool', False,
          description='on-line RLS identification of the bulk modulus feeds the law '
                      '(stewart_control.estimators)'),
    Param('law.g_sway', 'float', None, '-', 0.0, 20.0,
          description='modal_pressure_feedback: pressure gain of the sway modes'),
    Param('payload_kg', 'float', 0.0, 'kg', 0.0, 1e4,
          description='payload at the platform CoM (plant only; the law is not told)'),
    Param('plant.legs', 'string', 'exact', choices=('exact', 'paper', 'none'),
          description='leg dynamics model of the plant'),
    Param('sensor.pressure_offset_pa', 'float', 0.0, 'Pa', -1e7, 1e7,
          description='offset of every pressure sensor'),
    Param('sensor.pressure_noise_pa', 'float', 0.0, 'Pa', 0.0, 1e7,
          description="standard deviation of the pressure sensors' white noise"),
    Param('sensor.length_offset_m', 'float', 0.0, 'm', -0.1, 0.1,
          description='offset of every length sensor'),
    Param('sensor.length_noise_m', 'float', 0.0, 'm', 0.0, 0.1,
          description="standard deviation of the length sensors' white noise"),
    Param('sensor.velocity_noise_mps', 'float', 0.0, 'm/s', 0.0, 10.0,
          description="standard deviation of the velocity sensors' white noise"),
)
SWEEP_FIELDS_BY_NAME = {p.name: p for p in SWEEP_FIELDS}
#: Probes a run can measure, in the order they run.
PROBES = ('stability', 'kv_limit', 'x_sine')
#: Columns each probe writes.
PROBE_COLUMNS = {
    'stability': ('stable', 'decay_rate_per_s', 'final_p2p_m'),
    'kv_limit': ('kv_limit_per_s', 'kv_limit_analysis_per_s'),
    'x_sine': ('x_error_amplitude_m', 'x_error_rms_m', 'static_offset_m',
               'max_abs_leg_offset_m', 'peak_spool_fraction', 'beta_estimate_ratio'),
}
#: Columns every run writes besides its fields and probes.
RUN_COLUMNS = ('run_id', 'status', 'message', 'attempts', 'wall_s', 'worker')
RESOLVED_COLUMNS = ('kv_per_s', 'kp_per_m2', 'beta_plant_pa', 'beta_law_pa', 'beta_ratio')
#: Options of the probes (spec key ``options``), with their checks.
OPTIONS = (
    Param('stability_duration_s', 'float', 1.0, 's', 0.3, 60.0),
    Param('perturbation_m', 'float', 2e-6, 'm', 0.0, 1e-3, low_open=True),
    Param('kv_resolution', 'float', 0.03, '-', 0.0, 0.5, low_open=True),
    Param('x_sine_duration_s', 'float', 4.0, 's', 1.5, 60.0),
    Param('x_sine_settle_s', 'float', 1.0, 's', 0.0, 59.0),
    Param('x_sine_amplitude_m', 'float', 0.05, 'm', 0.0, 0.2, low_open=True),
    Param('x_sine_frequency_hz', 'float', 1.0, 'Hz', 0.0, 20.0, low_open=True),
)
OPTIONS_BY_NAME = {p.name: p for p in OPTIONS}
SPEC_KEYS = ('name', 'description', 'preset', 'probes', 'fixed', 'grid', 'random', 'seed',
             'options', 'retries')
#: Files of a sweep directory.
FILES = {'results': 'results.csv', 'spec': 'spec.json'}
SPEC_VERSION = 1


class SpecError(InputError):
    """A sweep spec that cannot run; the message names the key, the field or the value."""


class SchedulerError(StewartError, OSError):
    """The distributed scheduler cannot be reached."""


# -- the spec ----------------------------------------------------------------------------------
def _check_value(name, value, where):
    """Check one field value with its ``Param``; returns it converted."""
    if name in FIELDS_BY_NAME:
        if name == 'preset_name':
            raise SpecError(f'{where}: preset_name cannot be swept')
        try:
            return check_field(FIELDS_BY_NAME[name], value, where)
        except PresetError as exc:
            raise SpecError(str(exc)) from None
    if name in SWEEP_FIELDS_BY_NAME:
        try:
            return SWEEP_FIELDS_BY_NAME[name].check(value)
        except ParameterError as exc:
            raise SpecError(f'{where}: {exc}') from None
    raise SpecError(f'{where}: unknown field {name!r} (a preset field such as '
                    f'fluid.bulk_modulus_pa, or one of {", ".join(SWEEP_FIELDS_BY_NAME)})')


def _grid_values(name, entry, where):
    if isinstance(entry, dict):
        unknown = sorted(set(entry) - {'start', 'stop', 'num', 'scale'})
        if unknown:
            raise SpecError(f'{where}: {name}: unknown key {unknown[0]!r} (start, stop, num, '
                            'scale)')
        try:
            start, stop, num = float(entry['start']), float(entry['stop']), entry['num']
        except (KeyError, TypeError, ValueError):
            raise SpecError(f'{where}: {name} needs numbers start, stop and an integer num') \
                from None
        if isinstance(num, bool) or not isinstance(num, int) or num < 0:
            raise SpecError(f'{where}: {name}: num = {num!r} must be an integer >= 0')
        scale = entry.get('scale', 'linear')
        if scale == 'log':
            if start <= 0.0 or stop <= 0.0:
                raise SpecError(f'{where}: {name}: a log scale needs start, stop > 0')
            values = np.geomspace(start, stop, num).tolist()
        elif scale == 'linear':
            values = np.linspace(start, stop, num).tolist()
        else:
            raise SpecError(f'{where}: {name}: scale = {scale!r} must be linear or log')
    elif isinstance(entry, (list, tuple)):
        values = list(entry)
    else:
        values = [entry]
    if not values:
        raise SpecError(f'{where}: {name}: the grid is empty')
    return [_check_value(name, v, f'{where}: {name}') for v in values]


_DISTRIBUTIONS = ('uniform', 'loguniform', 'choice')


def _random_field(name, entry, where):
    if not isinstance(entry, dict) or len(entry) != 1 or next(iter(entry)) not in _DISTRIBUTIONS:
        raise SpecError(f'{where}: {name} = {entry!r} must be one of {{uniform: [low, high]}}, '
                        '{loguniform: [low, high]}, {choice: [values]}')
    kind, args = next(iter(entry.items()))
    if not isinstance(args, (list, tuple)) or not args:
        raise SpecError(f'{where}: {name}: {kind} needs a non-empty list')
    if kind == 'choice':
        return kind, [_check_value(name, v, f'{where}: {name}') for v in args]
    if len(args) != 2:
        raise SpecError(f'{where}: {name}: {kind} needs [low, high]')
    lo, hi = (_check_value(name, v, f'{where}: {name}') for v in args)
    if not (isinstance(lo, float) and isinstance(hi, float)) or hi < lo:
        raise SpecError(f'{where}: {name}: {kind} needs numbers low <= high, got {args!r}')
    if kind == 'loguniform' and lo <= 0.0:
        raise SpecError(f'{where}: {name}: loguniform needs low > 0')
    return kind, [lo, hi]


def _exclusive(names, where):
    for a, b in (('law.kv_per_s', 'law.kp_per_m2'),
                 ('law.bulk_modulus_pa', 'law.bulk_modulus_ratio')):
        if a in names and b in names:
            raise SpecError(f'{where}: give {a} or {b}, not both')


def validate_spec(doc, source='spec'):
    """Check a spec mapping and return it normalised (JSON-ready, every default filled).

    :raises SpecError: naming the key, field or value (unknown field, value out of range, empty
        grid, ...).
    """
    if not isinstance(doc, dict):
        raise SpecError(f'{source}: a sweep spec must be a mapping, got {type(doc).__name__}')
    unknown = sorted(set(doc) - set(SPEC_KEYS))
    if unknown:
        raise SpecError(f'{source}: unknown key {unknown[0]!r}; keys: {", ".join(SPEC_KEYS)}')
    out = {'version': SPEC_VERSION, 'name': str(doc.get('name', 'sweep')),
           'description': str(doc.get('description', '')), 'preset': doc.get('preset')}
    probes = doc.get('probes', ['stability', 'x_sine'])
    if isinstance(probes, str):
        probes = [probes]
    if not isinstance(probes, list) or not probes:
        raise SpecError(f'{source}: probes must be a non-empty list of {", ".join(PROBES)}')
    for p in probes:
        if p not in PROBES:
            raise SpecError(f'{source}: unknown probe {p!r}; probes: {", ".join(PROBES)}')
    out['probes'] = [p for p in PROBES if p in probes]
    fixed = doc.get('fixed') or {}
    if not isinstance(fixed, dict):
        raise SpecError(f'{source}: fixed must be a mapping of field: value')
    out['fixed'] = {k: _check_value(k, v, f'{source}: fixed') for k, v in fixed.items()}
    grid = doc.get('grid') or {}
    if not isinstance(grid, dict):
        raise SpecError(f'{source}: grid must be a mapping of field: values')
    out['grid'] = {k: _grid_values(k, v, f'{source}: grid') for k, v in grid.items()}
    rnd = doc.get('random')
    out['random'] = None
    if rnd is not None:
        if not isinstance(rnd, dict) or set(rnd) - {'n', 'fields'} or 'fields' not in rnd:
            raise SpecError(f'{source}: random must be {{n: N, fields: {{field: '
                            'distribution}}}')
        n = rnd.get('n', 0)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise SpecError(f'{source}: random: n = {n!r} must be an integer >= 1')
        if not isinstance(rnd['fields'], dict) or not rnd['fields']:
            raise SpecError(f'{source}: random: fields is empty')
        out['random'] = {'n': n, 'fields': {k: _random_field(k, v, f'{source}: random')
                                            for k, v in rnd['fields'].items()}}
    if not out['grid'] and out['random'] is None:
        raise SpecError(f'{source}: the grid is empty (no grid and no random draws)')
    names = list(out['fixed']) + list(out['grid']) + \
        list(out['random']['fields'] if out['random'] else [])
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SpecError(f'{source}: field {dup[0]!r} appears more than once (fixed, grid, '
                        'random)')
    _exclusive(names, source)
    seed = doc.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError(f'{source}: seed = {seed!r} must be an integer >= 0')
    out['seed'] = seed
    retries = doc.get('retries', 2)
    if isinstance(retries, bool) or not isinstance(retries, int) or not 0 <= retries <= 10:
        raise SpecError(f'{source}: retries = {retries!r} must be an integer in [0, 10]')
    out['retries'] = retries
    opts = doc.get('options') or {}
    if not isinstance(opts, dict):
        raise SpecError(f'{source}: options must be a mapping')
    bad = sorted(set(opts) - set(OPTIONS_BY_NAME))
    if bad:
        raise SpecError(f'{source}: options: unknown option {bad[0]!r}; options: '
                        f'{", ".join(OPTIONS_BY_NAME)}')
    checked = {}
    for p in OPTIONS:
        try:
            checked[p.name] = p.check(opts.get(p.name, p.default))
        except ParameterError as exc:
            raise SpecError(f'{source}: options: {exc}') from None
    if checked['x_sine_settle_s'] >= checked['x_sine_duration_s'] - 1.0 / \
            checked['x_sine_frequency_hz'] + 1e-9:
        raise SpecError(f'{source}: options: x_sine_settle_s leaves no whole period of the '
                        'sine before x_sine_duration_s')
    out['options'] = checked
    return out


def load_spec(path):
    """Read and validate a YAML spec file; returns the normalised spec.

    :raises SpecError: for a missing file, bad YAML or a bad spec (one line).
    """
    p = Path(path)
    if not p.is_file():
        raise SpecError(f'sweep spec {str(p)!r}: no such file')
    try:
        doc = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise SpecError(f'{p.name}: not valid YAML{where}') from None
    return validate_spec(doc, p.name)


def spec_hash(spec, base=None):
    """A short stable hash of a normalised spec and its preset's values (``base``, a Platform):
    what identifies a sweep directory.
    """
    doc = {'spec': spec, 'preset': None if base is None else
           {k: list(v) if isinstance(v, tuple) else v for k, v in base.values.items()}}
    text = json.dumps(doc, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def points(spec):
    """Every run's point (dict field -> value), in run order (grid first, then the draws).

    Draws are ``np.random.default_rng([seed, grid index, draw])``: the same for a resumed sweep.
    """
    grid = spec['grid']
    names = list(grid)
    combos = list(itertools.product(*(grid[n] for n in names))) if names else [()]
    out = []
    for gi, combo in enumerate(combos):
        base = dict(spec['fixed'])
        base.update(zip(names, combo))
        if spec['random'] is None:
            out.append(base)
            continue
        for d in range(spec['random']['n']):
            rng = np.random.default_rng([spec['seed'], gi, d])
            pt = dict(base)
            for name, (kind, args) in spec['random']['fields'].items():
                if kind == 'uniform':
                    pt[name] = float(rng.uniform(args[0], args[1]))
                elif kind == 'loguniform':
                    pt[name] = float(math.exp(rng.uniform(math.log(args[0]),
                                                          math.log(args[1]))))
                else:
                    pt[name] = args[int(rng.integers(len(args)))]
            out.append(pt)
    return out


def field_names(spec):
    """The field columns of a spec's table: fixed, grid and random fields, in that order."""
    names = list(spec['fixed']) + list(spec['grid'])
    if spec['random']:
        names += list(spec['random']['fields'])
    return names


def columns(spec):
    """Every column of the results table, in order."""
    cols = list(RUN_COLUMNS) + field_names(spec) + list(RESOLVED_COLUMNS)
    for probe in spec['probes']:
        cols += PROBE_COLUMNS[probe]
    return cols


def base_platform(spec, default=None):
    """The spec's preset (``preset`` key), else ``default`` (a Platform or a name), else the
    default preset.
    """
    if spec.get('preset'):
        return load_preset(spec['preset'])
    if default is None:
        return load_preset()
    return load_preset(default) if isinstance(default, (str, Path)) else default


def point_platform(base, point):
    """The plant's preset of a point: ``base`` with the point's preset fields."""
    values = dict(base.values)
    changed = False
    for name, value in point.items():
        if name in FIELDS_BY_NAME:
            values[name] = list(value) if isinstance(value, tuple) else value
            changed = True
    return platform_from_values(values, 'sweep point') if changed else base


def check_points(spec, base):
    """Build every point's preset once (whole-preset checks), so a bad one fails up front.

    :raises SpecError: naming the run and the reason.
    """
    for i, pt in enumerate(points(spec)):
        try:
            point_platform(base, pt)
        except PresetError as exc:
            raise SpecError(f'run {i}: {exc}') from None


# -- sensors -----------------------------------------------------------------------------------
class SensorModel:
    """Offsets and white noise on the measured ``leg_state`` (n, 3) (length, velocity, P_c).

    :param offsets: (3,) [m, m/s, Pa] added to every leg's columns.
    :param noise: (3,) standard deviations [m, m/s, Pa].
    :param rng: ``numpy.random.Generator`` of the noise (``None``: no noise).
    """

    def __init__(self, offsets=(0.0, 0.0, 0.0), noise=(0.0, 0.0, 0.0), rng=None):
        self.offsets = np.asarray(offsets, dtype=np.float64)
        self.noise = np.asarray(noise, dtype=np.float64)
        self.rng = rng if np.any(self.noise > 0.0) else None

    @classmethod
    def of_point(cls, point, rng=None):
        """The sensors of a sweep point (``sensor.*`` fields)."""
        get = point.get
        return cls((get('sensor.length_offset_m', 0.0), 0.0,
                    get('sensor.pressure_offset_pa', 0.0)),
                   (get('sensor.length_noise_m', 0.0), get('sensor.velocity_noise_mps', 0.0),
                    get('sensor.pressure_noise_pa', 0.0)), rng)

    def without_noise(self):
        """The same offsets, no noise."""
        return SensorModel(self.offsets, (0.0, 0.0, 0.0))

    def apply(self, y):
        """The measured ``leg_state`` of the true one (n, 3)."""
        out = np.asarray(y, dtype=np.float64) + self.offsets
        if self.rng is not None:
            out = out + self.rng.standard_normal(out.shape) * self.noise
        return out


class SensedLaw:
    """A law that sees the ``leg_state`` through a :class:`SensorModel` (the plant does not)."""

    def __init__(self, law, sensors):
        self.law = law
        self.sensors = sensors

    def __getattr__(self, name):
        return getattr(self.__dict__['law'], name)

    def reset(self):
        """Reset the wrapped law."""
        self.law.reset()

    def update(self, setpoint, measured, feedforward=None):
        """The wrapped law on the sensed ``leg_state``."""
        return self.law.update(setpoint, self.sensors.apply(measured), feedforward)


class _SensedPlant:
    """What :func:`gain_margin.trim_setpoint` reads of a plant, through the sensors."""

    def __init__(self, plant, sensors):
        self.plant, self.sensors = plant, sensors

    def leg_state(self, x):
        return self.sensors.apply(self.plant.leg_state(x))


# -- one run -----------------------------------------------------------------------------------
def _law_setup(base, plant_platform, point):
    """Resolved gains and bulk moduli of a point, and a factory of its law."""
    name = point.get('law', 'pressure_feedback')
    beta_plant = plant_platform.actuator.bulk_modulus
    if 'law.bulk_modulus_pa' in point:
        beta_law = float(point['law.bulk_modulus_pa'])
    else:
        beta_law = beta_plant * float(point.get('law.bulk_modulus_ratio', 1.0))
    if 'law.kp_per_m2' in point:
        kp = float(point['law.kp_per_m2'])
    elif 'law.kv_per_s' in point:
        kp = analysis.kp_from_kv(plant_platform, point['law.kv_per_s'])
    else:
        ctl = plant_platform.control
        kp = ctl.kp_p_only if name == 'p' else ctl.kp_pressure_feedback
    kv = analysis.kv_from_kp(plant_platform, kp)
    identify = bool(point.get('law.identify_bulk_modulus', False))
    if identify and name == 'p':
        raise InputError('law.identify_bulk_modulus needs a law with pressure feedback, not p')
    kwargs = {}
    if name == 'modal_pressure_feedback' and point.get('law.g_sway') is not None:
        kwargs['modal_gains'] = {'sway': point['law.g_sway']}
    if name == 'model_based':
        kwargs['kq'] = analysis.flow_gain(plant_platform)

    def factory(platform, kp_, n_legs):
        # the law (and its estimator) knows the run's preset, except the bulk modulus it
        # assumes (law.bulk_modulus_*); the payload is the plant's alone
        law = make_law(name, plant_platform, kp=kp_, n_legs=n_legs, bulk_modulus=beta_law,
                       **kwargs)
        if identify:
            from stewart_control.estimators import AdaptiveBulkModulusLaw
            law = AdaptiveBulkModulusLaw(law, plant_platform)
        return law

    resolved = {'kv_per_s': kv, 'kp_per_m2': kp, 'beta_plant_pa': beta_plant,
                'beta_law_pa': beta_law, 'beta_ratio': beta_law / beta_plant}
    return factory, resolved


def _stability(plant, factory, kp, sensors, opts):
    from stewart_sim.experiments import gain_margin as gm
    law = SensedLaw(factory(plant.platform, kp, plant.n_legs), sensors)
    x0, u0 = plant.equilibrium()
    l_trim = gm.trim_setpoint(_SensedPlant(plant, sensors.without_noise()), law.law, x0, u0)
    step = gm.mode_perturbation(plant, opts['perturbation_m'])
    k_total = int(round(opts['stability_duration_s'] / plant.control_period))
    from stewart_sim.closed_loop import run_closed_loop
    res = run_closed_loop(plant, law, np.tile(l_trim + step, (k_total, 1)), x0=x0, u0=u0)
    run = {'t': res.t, 'deviation': res.length - plant.leg_state(x0)[:, 0], 'step': step}
    d = dict(gm.DEFINITIONS['local'])
    mids, amps = gm.envelope(run['t'], run['deviation'], d['fit_from_s'], d['window_s'])
    rate = float(np.polyfit(mids, np.log(np.maximum(amps, 1e-300)), 1)[0])
    if hasattr(law.law, 'estimator'):
        # an identifying law moves its own equilibrium while it learns (eq. 39's offset goes
        # with 1 / beta): stable when the oscillation decays to below where it started
        grew = bool(amps[-1] >= np.max(np.abs(step)))
    else:
        grew = bool(np.max(amps) > gm.GROWTH_FACTOR * np.max(np.abs(step)))
    return {'stable': bool(rate < 0.0 and not grew), 'decay_rate_per_s': rate,
            'final_p2p_m': float(amps[-1])}


def _kv_limit(plant, factory, point, sensors, opts, base):
    """Largest stable K_v by geometric bisection, from the linear analysis' prediction."""
    pl = plant.platform
    ratio = None
    beta_plant = pl.actuator.bulk_modulus
    if 'law.bulk_modulus_pa' in point:
        ratio = float(point['law.bulk_modulus_pa']) / beta_plant
    else:
        ratio = float(point.get('law.bulk_modulus_ratio', 1.0))
    predicted = platform_kv_limit(pl, ratio, plant.payload_mass)
    quiet = sensors.without_noise()

    def stable(kv):
        return _stability(plant, factory, analysis.kp_from_kv(pl, kv), quiet, opts)['stable']

    guess = min(max(predicted, 1.0), 2000.0)
    lo, hi = guess / 1.15, guess * 1.15
    for _ in range(12):
        if stable(lo):
            break
        hi, lo = lo, lo / 1.6
    else:
        return {'kv_limit_per_s': 0.0, 'kv_limit_analysis_per_s': predicted}
    for _ in range(12):
        if not stable(hi):
            break
        lo, hi = hi, hi * 1.6
    else:
        return {'kv_limit_per_s': math.inf, 'kv_limit_analysis_per_s': predicted}
    while hi / lo - 1.0 > opts['kv_resolution']:
        mid = math.sqrt(lo * hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return {'kv_limit_per_s': math.sqrt(lo * hi), 'kv_limit_analysis_per_s': predicted}


def platform_kv_limit(platform, beta_ratio=1.0, payload_mass=0.0, underlap_gain=None):
    """Linear prediction of the platform's ``K_v`` limit [1/s] under pressure feedback.

    The smallest ``K_v,max`` over the oil-spring modes
    (:func:`stewart_control.analysis.modal_table`, exact mass model) with the law's bulk modulus
    ``beta_ratio`` times the plant's: its pressure term is then ``g_p = 1 / beta_ratio`` times
    the one that cancels the oil compression. With an underlapped valve the small-signal flow
    gain inside the lap applies (``underlap_gain`` default
    :func:`stewart_control.analysis.lap_gain_ratio`; 1 for a critically lapped valve).
    """
    if underlap_gain is None:
        underlap_gain = analysis.lap_gain_ratio(platform) if \
            platform.actuator.underlap > 0.0 else 1.0
    rows = analysis.modal_table(platform, 40.0, payload_mass=payload_mass, mass_model='exact',
                                pressure_gain=1.0 / float(beta_ratio),
                                underlap_gain=underlap_gain)
    return float(min(r['kv_max_pf'] for r in rows))


def _x_sine(plant, factory, kp, sensors, opts):
    from stewart_control.feedforward import leg_references
    from stewart_control.trajectories import sample_times, sine
    from stewart_sim.closed_loop import run_closed_loop
    from stewart_sim.experiments.x_sine import fit_sinusoid
    from stewart_sim.plant import pose_of_state
    pl = plant.platform
    f = opts['x_sine_frequency_hz']
    t = sample_times(opts['x_sine_duration_s'], plant.control_period)
    traj = sine(t, 'x', opts['x_sine_amplitude_m'], f, pl, smooth_start_s=min(0.5, 0.5 / f))
    setpoints, ff = leg_references(pl, *traj, legs='exact')
    inner = factory(pl, kp, plant.n_legs)
    law = SensedLaw(inner, sensors)
    res = run_closed_loop(plant, law, setpoints, feedforward=ff if inner.name == 'model_based'
                          else None, record_states=True)
    periods = math.floor((opts['x_sine_duration_s'] - opts['x_sine_settle_s']) * f + 1e-9)
    w = (t >= opts['x_sine_settle_s'] - 1e-12) & (t < opts['x_sine_settle_s'] + periods / f
                                                   - 1e-9)
    err_x = traj.poses[w, 0] - pose_of_state(res.states[w])[:, 0]
    fit = fit_sinusoid(t[w], err_x, f)
    leg_mean = np.mean(res.error[w], axis=0)
    est = getattr(inner, 'estimator', None)
    return {'x_error_amplitude_m': fit['amplitude'],
            'x_error_rms_m': float(np.sqrt(np.mean(err_x ** 2))),
            'static_offset_m': float(np.mean(leg_mean)),
            'max_abs_leg_offset_m': float(np.max(np.abs(leg_mean))),
            'peak_spool_fraction': float(np.max(np.abs(res.spool[w])) / pl.actuator.spool_max),
            'beta_estimate_ratio': (float(np.mean(est.beta)) / pl.actuator.bulk_modulus
                                    if est is not None else None)}


def run_point(spec, point, run_id, base=None):
    """One run: build the plant and the law of ``point`` and measure the spec's probes.

    A pure function of its arguments (the noise is seeded by ``spec['seed']`` and ``run_id``).
    An error of the physics (e.g. a payload the supply pressure cannot hold) gives a row with
    ``status = 'error'`` and the message; it is not retried.

    :param spec: normalised spec (:func:`validate_spec`).
    :param point: the run's fields (from :func:`points`).
    :param run_id: index of the run.
    :param base: the spec's preset (default :func:`base_platform`).
    :returns: dict of the columns of :func:`columns` (without ``attempts``).
    """
    t0 = time.perf_counter()
    row = {'run_id': int(run_id), 'status': 'ok', 'message': '', 'worker':
           f'{os.uname().nodename}:{os.getpid()}'}
    row.update({k: point.get(k) for k in field_names(spec)})
    try:
        from stewart_sim.plant import Plant
        base = base_platform(spec) if base is None else base
        plant_pl = point_platform(base, point)
        plant = Plant(plant_pl, legs=point.get('plant.legs', 'exact'),
                      payload_mass=float(point.get('payload_kg', 0.0)))
        factory, resolved = _law_setup(base, plant_pl, point)
        row.update(resolved)
        opts = spec['options']
        for probe in spec['probes']:
            rng = np.random.default_rng([spec['seed'], int(run_id), PROBES.index(probe)])
            sensors = SensorModel.of_point(point, rng)
            if probe == 'stability':
                row.update(_stability(plant, factory, resolved['kp_per_m2'], sensors, opts))
            elif probe == 'kv_limit':
                row.update(_kv_limit(plant, factory, point, sensors, opts, base))
            else:
                row.update(_x_sine(plant, factory, resolved['kp_per_m2'], sensors, opts))
    except StewartError as exc:
        row['status'] = 'error'
        row['message'] = ' '.join(str(exc).split())
    row['wall_s'] = time.perf_counter() - t0
    return row


# -- the results table -------------------------------------------------------------------------
def _cell(value):
    if value is None:
        return ''
    if isinstance(value, (bool, np.bool_)):
        return 'true' if value else 'false'
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (list, tuple)):
        return json.dumps(list(value))
    return str(value)


class ResultsTable:
    """The CSV table of a sweep: a header, then one row per completed run, appended.

    Every row goes out in one ``os.write`` of a complete line (a killed sweep leaves whole rows;
    an interrupted last line, which only this class writes, is cut off on the next open).

    :param path: the CSV file; :param cols: its columns (:func:`columns`).
    """

    def __init__(self, path, cols):
        self.path = Path(path)
        self.cols = list(cols)
        self.done = {}
        if self.path.exists():
            self._read_existing()
        else:
            self._write_line(self.cols)
        self._last_sync = time.monotonic()

    def _read_existing(self):
        data = self.path.read_bytes()
        if data and not data.endswith(b'\n'):
            cut = data.rfind(b'\n') + 1
            with open(self.path, 'r+b') as fh:
                fh.truncate(cut)
            data = data[:cut]
        rows = list(csv.reader(io.StringIO(data.decode())))
        if not rows or rows[0] != self.cols:
            raise SpecError(f'{self.path}: its columns are not those of this spec (a sweep of '
                            'another spec?)')
        for r in rows[1:]:
            rec = dict(zip(self.cols, r))
            self.done[int(rec['run_id'])] = rec

    def completed(self):
        """Run ids whose last row is final (``ok`` or ``error``; ``failed`` runs again)."""
        return {k for k, r in self.done.items() if r['status'] in ('ok', 'error')}

    def _write_line(self, cells):
        buf = io.StringIO()
        csv.writer(buf, lineterminator='\n').writerow(cells)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, buf.getvalue().encode())
            if time.monotonic() - getattr(self, '_last_sync', 0.0) > 1.0:
                os.fsync(fd)
                self._last_sync = time.monotonic()
        finally:
            os.close(fd)

    def append(self, row):
        """Write one run's row (a dict of the columns; missing ones are empty)."""
        self._write_line([_cell(row.get(c)) for c in self.cols])
        self.done[int(row['run_id'])] = {c: _cell(row.get(c)) for c in self.cols}


def read_results(path):
    """The results table as a :class:`pandas.DataFrame`, the last row of each run."""
    import pandas as pd
    df = pd.read_csv(path)
    return df.drop_duplicates('run_id', keep='last').sort_values('run_id').reset_index(drop=True)


_LOCKS = {}


def _lock(out):
    """Hold an exclusive lock on ``out/.sweep.lock`` for the life of this process.

    :raises SpecError: if another process is running a sweep in ``out``.
    """
    import fcntl
    key = str(Path(out).resolve())
    if key in _LOCKS:
        return
    fh = open(Path(out) / '.sweep.lock', 'a+')
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise SpecError(f'{out} is in use by another running sweep') from None
    _LOCKS[key] = fh


def clear(out_dir):
    """Remove a sweep directory's table, spec and report files, if a sweep wrote them (its
    ``spec.json`` is there); nothing else. For experiments that own their sweep directories.
    """
    out = Path(out_dir)
    if not (out / FILES['spec']).is_file():
        return
    for name in list(FILES.values()) + ['report.md', 'summary.json']:
        (out / name).unlink(missing_ok=True)
    for png in out.glob('sweep_*.png'):
        png.unlink()


def release(out_dir):
    """Release this process's lock on a sweep directory (if it holds one)."""
    fh = _LOCKS.pop(str(Path(out_dir).resolve()), None)
    if fh is not None:
        fh.close()


def prepare_out_dir(out_dir, spec, base=None):
    """Create or reopen a sweep directory for ``spec`` on the preset ``base``.

    :returns: ``(ResultsTable, resumed)``.
    :raises SpecError: if the directory holds another spec's sweep, or files of our names that
        no sweep wrote (nothing is overwritten that this tool did not write).
    """
    from stewart_sim.report import ensure_out_dir
    out = ensure_out_dir(out_dir)
    _lock(out)
    spec_file = out / FILES['spec']
    results = out / FILES['results']
    digest = spec_hash(spec, base)
    if spec_file.exists():
        try:
            stored = json.loads(spec_file.read_text())
        except (OSError, ValueError):
            raise SpecError(f'{spec_file}: not a sweep spec written by stewart sweep') from None
        if stored.get('hash') != digest:
            raise SpecError(f'{out} holds a sweep of another spec or preset (hash '
                            f'{stored.get("hash")}, this one {digest}): choose another --out')
        return ResultsTable(results, columns(spec)), results.exists()
    if results.exists():
        raise SpecError(f'{results} exists but no sweep spec beside it: not overwriting it')
    spec_file.write_text(json.dumps({'hash': digest, 'spec': spec}, indent=1) + '\n')
    return ResultsTable(results, columns(spec)), False


# -- executors ---------------------------------------------------------------------------------
def _worker_main(conn, base_values):
    """A local worker process: receive ``(run_id, spec, point)``, send back the row."""
    os.environ.setdefault('NUMBA_NUM_THREADS', '1')
    base = platform_from_values(base_values, 'sweep') if base_values is not None else None
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        run_id, spec, point = msg
        conn.send((run_id, run_point(spec, point, run_id, base)))


def _local_pool(tasks, spec, base, workers, retries, on_row):
    import multiprocessing as mp
    from multiprocessing.connection import wait
    ctx = mp.get_context('spawn')
    pending = list(tasks)
    attempts = {rid: 0 for rid, _ in tasks}
    busy = {}                     # worker -> (run_id, point)
    procs = []
    base_values = dict(base.values) if base is not None else None

    def start():
        parent, child = ctx.Pipe()
        p = ctx.Process(target=_worker_main, args=(child, base_values), daemon=True)
        p.start()
        child.close()
        p.conn = parent
        procs.append(p)
        return p

    def assign(p):
        if pending:
            rid, pt = pending.pop(0)
            attempts[rid] += 1
            busy[p] = (rid, pt)
            p.conn.send((rid, spec, pt))

    try:
        for _ in range(max(1, min(workers, len(pending)))):
            assign(start())
        while busy:
            ready = wait([p.conn for p in busy] + [p.sentinel for p in busy])
            for p in list(busy):
                got = None
                if p.conn in ready:
                    try:
                        got = p.conn.recv()
                    except (EOFError, OSError):
                        got = None          # it died (before or while sending)
                if got is not None:
                    rid, row = got
                    busy.pop(p)
                    row['attempts'] = attempts[rid]
                    on_row(row)
                    assign(p)
                elif p.conn in ready or p.sentinel in ready:
                    rid, pt = busy.pop(p)
                    procs.remove(p)
                    p.join()
                    if attempts[rid] <= retries:
                        pending.insert(0, (rid, pt))
                    else:
                        on_row({'run_id': rid, 'status': 'failed', 'attempts': attempts[rid],
                                'message': f'the worker died {attempts[rid]} times (exit '
                                           f'code {p.exitcode})',
                                **{k: pt.get(k) for k in field_names(spec)}})
                    if pending:
                        assign(start())
    finally:
        for p in procs:
            try:
                p.conn.send(None)
            except OSError:
                pass
        for p in procs:
            p.join(timeout=5)
            if p.is_alive():
                p.kill()


def connect(address, timeout_s=10.0):
    """A :class:`distributed.Client` of the scheduler at ``address``.

    :raises SchedulerError: one line naming the address when it cannot be reached.
    """
    from distributed import Client
    try:
        return Client(address, timeout=f'{timeout_s}s')
    except (OSError, TimeoutError, ValueError) as exc:
        reason = ' '.join(str(exc).split()) or type(exc).__name__
        raise SchedulerError(f'cannot reach the Dask scheduler {address!r}: {reason}') \
            from None


def _dask(tasks, spec, base, client, on_row):
    from distributed import as_completed
    base_values = dict(base.values) if base is not None else None
    digest = spec_hash(spec)
    futures = {}
    for rid, pt in tasks:
        fut = client.submit(_dask_run, spec, pt, rid, base_values, key=f'sweep-{digest}-{rid}',
                            pure=False)
        futures[fut] = (rid, pt)
    for fut in as_completed(list(futures), loop=client.loop):
        rid, pt = futures[fut]
        try:
            row = fut.result()
        except Exception as exc:   # noqa: BLE001 (KilledWorker and friends: the run failed)
            row = {'run_id': rid, 'status': 'failed',
                   'message': ' '.join(f'{type(exc).__name__}: {exc}'.split()),
                   **{k: pt.get(k) for k in field_names(spec)}}
        on_row(row)


def _dask_run(spec, point, run_id, base_values):
    base = platform_from_values(base_values, 'sweep') if base_values is not None else None
    return run_point(spec, point, run_id, base)


def execute(spec, out_dir, *, base=None, workers=None, scheduler=None, progress=None,
            limit=None):
    """Run every run of ``spec`` not yet in ``out_dir``'s table, appending rows as they finish.

    :param base: the spec's preset (default :func:`base_platform`).
    :param workers: local worker processes (default all cores); ignored with ``scheduler``.
    :param scheduler: a Dask scheduler address (``tcp://host:port``) or a
        :class:`distributed.Client`; ``None``: local cores.
    :param progress: ``progress(done, total)`` after each row, or ``None``.
    :param limit: run at most this many (``None``: all).
    :returns: dict ``total``, ``skipped`` (already done), ``ran``, ``ok``, ``errors``,
        ``failed``, ``wall_s``, ``sim_s`` (platform-seconds simulated by the runs that ran).
    """
    base = base_platform(spec) if base is None else base
    check_points(spec, base)
    table, _ = prepare_out_dir(out_dir, spec, base)
    pts = points(spec)
    done = table.completed()
    tasks = [(i, pt) for i, pt in enumerate(pts) if i not in done]
    if limit is not None:
        tasks = tasks[:int(limit)]
    counts = {'ok': 0, 'error': 0, 'failed': 0}
    t0 = time.perf_counter()

    def on_row(row):
        table.append(row)
        counts[row['status']] = counts.get(row['status'], 0) + 1
        if progress is not None:
            progress(sum(counts.values()), len(tasks))

    try:
        if tasks and scheduler is None:
            _local_pool(tasks, spec, base, workers or os.cpu_count() or 1, spec['retries'],
                        on_row)
        elif tasks:
            own = isinstance(scheduler, str)
            client = connect(scheduler) if own else scheduler
            try:
                _dask(tasks, spec, base, client, on_row)
            finally:
                if own:
                    client.close()
    finally:
        release(out_dir)
    return {'total': len(pts), 'skipped': len(pts) - len(tasks) if limit is None else
            len(done), 'ran': len(tasks), 'ok': counts['ok'], 'errors': counts['error'],
            'failed': counts['failed'], 'wall_s': time.perf_counter() - t0,
            'sim_s': len(tasks) * sim_seconds_per_run(spec)}


def sim_seconds_per_run(spec):
    """Platform-seconds a run simulates, not counting the ``kv_limit`` bisection's trials."""
    opts = spec['options']
    total = 0.0
    if 'stability' in spec['probes']:
        total += opts['stability_duration_s']
    if 'x_sine' in spec['probes']:
        total += opts['x_sine_duration_s']
    return total
