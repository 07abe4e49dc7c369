"""Exceptions that carry a one-line, user-facing message.

The CLI prints ``str(exc)`` of any :class:`ShellbodyError` and exits non-zero,
so every message names the file, key, element or node at fault.
"""


class ShellbodyError(Exception):
    """Base class of all errors caused by user input."""


class MeshError(ShellbodyError):
    """A mesh that is malformed: bad geometry, topology or file."""


class SceneError(ShellbodyError):
    """A scene file that is malformed or describes an ill-posed problem."""


class SolveError(ShellbodyError):
    """A solve that cannot proceed, such as a singular stiffness."""


class ShellbodyWarning(UserWarning):
    """A result that holds but is degraded; the CLI prints it as one ``shellbody: warning:`` line."""
