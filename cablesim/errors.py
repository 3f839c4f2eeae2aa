"""Typed exceptions. The CLI turns each into one line on stderr and a non-zero exit."""


class CablesimError(Exception):
    """Base class of every error cablesim raises on purpose."""


class ModelError(CablesimError):
    """A model file is missing, malformed, or lacks an element the robot needs."""


class ScenarioError(CablesimError):
    """Unknown scenario or an inconsistent scenario description."""


class SettingsError(CablesimError):
    """Unknown setting key or a value out of its range."""


class ControllerError(CablesimError):
    """Unknown controller, or a controller that returned an unusable command."""


class SolverError(ControllerError):
    """An optimization problem could not be solved and no fallback applies."""


class SimulationDiverged(CablesimError):
    """The physics state became non-finite or left its valid region."""


class RenderError(CablesimError):
    """No OpenGL context could be opened for offscreen rendering."""


class RunInterrupted(CablesimError):
    """SIGINT or SIGTERM stopped the run; ``signum`` gives the exit status 128 + signum."""

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.signum = signum


class SweepInterrupted(RunInterrupted):
    """SIGINT or SIGTERM stopped a sweep: its finished rows are kept and the same call resumes."""


class OutputError(CablesimError):
    """An output path cannot be created or written."""
