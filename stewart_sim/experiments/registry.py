# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The registry of the experiments that reproduce the paper.

An experiment is a module with a ``run(platform, out_dir, args) -> dict`` function: it writes its
files into ``out_dir`` and returns a JSON-ready summary. :data:`EXPERIMENTS` maps the command-line
name (``stewart experiment NAME``) to an :class:`Experiment` that holds ``run`` and, optionally,
the functions that add its command-line options, format its summary for a terminal and write its
section of a markdown report. To add one: write the module, then one :func:`register` call below.
"""

from dataclasses import dataclass
from typing import Callable, Optional


@dataclass(frozen=True)
class Experiment:
    """One registered experiment.

    :param name: command-line name, e.g. ``'leg-dynamics'``.
    :param help: one line for ``stewart experiment --help``.
    :param run: ``run(platform, out_dir, args) -> dict``; ``args`` is an argparse namespace or
        ``None`` (defaults).
    :param add_arguments: ``add_arguments(parser)``, the experiment's own options, or ``None``.
    :param text_summary: ``text_summary(summary) -> str`` for the terminal, or ``None``.
    :param report_section: ``report_section(summary, prefix) -> str`` (markdown; ``prefix`` is the
        experiment directory relative to the report), or ``None``.
    """

    name: str
    help: str
    run: Callable
    add_arguments: Optional[Callable] = None
    text_summary: Optional[Callable] = None
    report_section: Optional[Callable] = None

    @property
    def dir_name(self):
        """Subdirectory used when several experiments share an output directory."""
        return self.name.replace('-', '_')


#: name -> :class:`Experiment`, in the order they were registered.
EXPERIMENTS = {}


def register(experiment):
    """Add ``experiment`` to :data:`EXPERIMENTS` and return it.

    :raises ValueError: if the name is taken or is ``'all'``.
    """
    if experiment.name in EXPERIMENTS or experiment.name == 'all':
        raise ValueError(f'experiment name {experiment.name!r} is already used')
    EXPERIMENTS[experiment.name] = experiment
    return experiment


def run_experiment(name, platform, out_dir, args=None):
    """Run one registered experiment.

    :raises KeyError: for an unknown name.
    """
    return EXPERIMENTS[name].run(platform, out_dir, args)


def _register_builtin():
    from stewart_sim.experiments import (
        bandwidth,
        bulk_modulus_id,
        cueing,
        gain_margin,
        leg_dynamics,
        modes,
        noise_identification,
        robustness,
        setpoint_smoothing,
        sway_damping,
        x_sine,
    )
    for module in (leg_dynamics, noise_identification, modes, gain_margin, bandwidth, x_sine,
                   robustness, bulk_modulus_id, sway_damping, setpoint_smoothing, cueing):
        register(Experiment(module.NAME, module.HELP, module.run,
                            getattr(module, 'add_arguments', None),
                            getattr(module, 'text_summary', None),
                            getattr(module, 'report_section', None)))
    from stewart_sim.experiments import fidelity
    for name, help_text, run, text, section in fidelity.EXPERIMENTS:
        register(Experiment(name, help_text, run, None, text, section))


_register_builtin()
