"""The package's typed errors: one base, :class:`TwmrError`, and one subclass per error family.

This module is the bottom of the package (it imports nothing from it): every layer may raise these.
The command line (:mod:`twmr_drake.cli`) turns any :class:`TwmrError` into one line on stderr and
exit status 2; a library caller can catch the family it cares about, or :class:`TwmrError` for all.

Families that are wrong *values* (a field out of its range, an unknown name) also subclass
``ValueError``, so ``except ValueError`` keeps working; :class:`OutputError` subclasses ``OSError``.
Each family's class says what it covers.
"""

__all__ = [
    "TwmrError",
    "ScenarioError",
    "HardwareConfigError",
    "DesignError",
    "CertificateError",
    "SoundnessError",
    "SweepConfigError",
    "CalibrationError",
    "LogReadError",
    "SimulationError",
    "OutputError",
]


class TwmrError(Exception):
    """Base of the package's errors.

    The message is one line that names the offending field (or file, or option) and what is
    allowed, e.g. ``"period must be positive and finite, got 0.0"``.
    """


class ScenarioError(TwmrError, ValueError):
    """A scenario that cannot be loaded or makes no sense; the message names the field."""


class HardwareConfigError(TwmrError, ValueError):
    """A hardware profile that cannot be loaded or makes no sense; the message names the file and
    field."""


class DesignError(TwmrError, ValueError):
    """A linear design that cannot be made: no equilibrium on the slope, Q or R out of range, no
    stabilizing LQR solution, a sampling period that is not positive."""


class CertificateError(TwmrError, ValueError):
    """A region-of-attraction certificate that cannot be made (bad torque limit, an unstable
    closed loop) or read (a certificate JSON lacking keys)."""


class SoundnessError(TwmrError, AssertionError):
    """A certificate failed its simulation check (the message lists the failing states)."""


class SweepConfigError(TwmrError, ValueError):
    """A sweep config that cannot be loaded or makes no sense; the message names the field."""


class CalibrationError(TwmrError, ValueError):
    """A calibration that cannot run as asked: an empty or inconsistent box, an unknown parameter
    or experiment, a budget or fraction out of range."""


class SimulationError(TwmrError, RuntimeError):
    """A run that cannot go on: the integrator failed (e.g. its step size fell below the minimum),
    or the run exceeded its budget of integrator steps or wall-clock time
    (``twmr_drake/sim/integrator.py``)."""


class LogReadError(TwmrError, ValueError):
    """An MCAP log that cannot be read back (not a file, not an MCAP file, truncated or damaged, an
    unknown encoding, a malformed message, inconsistent channels); the message names the file."""


class OutputError(TwmrError, OSError):
    """An output (file or directory) that cannot be written; the message names the path."""
