"""Exceptions of the ``macpherson`` package.

One base, :class:`SuspensionError`, and a few precise kinds. Each carries what is needed to
debug: the file and element for input errors, the travel position, residual and iteration
count for solver failures.

Hierarchy rules (checked by ``tests/test_api_hygiene.py``):

* every class here derives from :class:`SuspensionError`;
* the input errors (:class:`FormatError`, :class:`ToleranceFileError`, :class:`ModelError`,
  :class:`OutputPathError`, :class:`OutputValueError`) also derive from :class:`ValueError`,
  so ``except ValueError`` catches a bad argument whichever package raised it;
* no class shares its name with one of :mod:`reliability.exceptions`: the equilibrium Newton's
  failure is :class:`EquilibriumConvergenceError` (a kind of :class:`AssemblyError`), the
  reliability methods' is :class:`reliability.exceptions.ConvergenceError`; the two are
  unrelated on purpose (one is a mechanism that does not assemble, the other an optimizer
  that does not converge). ``ConvergenceError`` is kept here as an alias of
  :class:`EquilibriumConvergenceError` for existing code.
"""

from __future__ import annotations

__all__ = [
    "SuspensionError",
    "FormatError",
    "ModelError",
    "AssemblyError",
    "EquilibriumConvergenceError",
    "SingularConfigurationError",
    "ToleranceFileError",
    "ViewerError",
    "ExecutionError",
    "OutputPathError",
    "OutputValueError",
]


class SuspensionError(Exception):
    """Base class of every error raised by :mod:`macpherson`."""


class FormatError(SuspensionError, ValueError):
    """A suspension description (URDF with extensions) is malformed or incomplete.

    Attributes:
        path: File the description came from (``"<string>"`` when parsed from text).
        element: The offending element, e.g. ``"sus:linear_bushing 'A'"``.
    """

    def __init__(self, message: str, *, path: str = "<string>", element: str | None = None):
        self.path = str(path)
        self.element = element
        where = f"{self.path}" + (f", {element}" if element else "")
        super().__init__(f"{where}: {message}")


class ModelError(SuspensionError, ValueError):
    """A valid description that cannot be turned into a model, or a bad option value
    (an unknown mode, a travel outside the model's range, a malformed batch table...)."""


class AssemblyError(SuspensionError):
    """The mechanism cannot be assembled or driven to the requested position.

    Attributes:
        travel: Wheel travel [m] at which it failed (``None`` when not travel-related).
        residual: Norm of the equilibrium/constraint residual at the last iterate.
        iterations: Newton iterations taken.
    """

    def __init__(
        self,
        message: str,
        *,
        travel: float | None = None,
        residual: float | None = None,
        iterations: int | None = None,
    ):
        self.travel = travel
        self.residual = residual
        self.iterations = iterations
        parts = [message]
        if travel is not None:
            parts.append(f"travel = {travel * 1e3:+.3f} mm")
        if residual is not None:
            parts.append(f"residual = {residual:.3e}")
        if iterations is not None:
            parts.append(f"iterations = {iterations}")
        super().__init__("; ".join(parts))


class EquilibriumConvergenceError(AssemblyError):
    """The equilibrium Newton did not converge (travel out of reach, or too large a step)."""


#: Alias of :class:`EquilibriumConvergenceError` kept for existing code (it is *not*
#: :class:`reliability.exceptions.ConvergenceError`).
ConvergenceError = EquilibriumConvergenceError


class SingularConfigurationError(AssemblyError):
    """The equilibrium (KKT) matrix is singular: a free motion is not restrained."""


class ToleranceFileError(SuspensionError, ValueError):
    """A tolerance file is malformed, incomplete or names unknown elements.

    Attributes:
        path: The tolerance file.
        variable: The design variable concerned, if any.
    """

    def __init__(self, message: str, *, path: str = "<string>", variable: str | None = None):
        self.path = str(path)
        self.variable = variable
        where = self.path + (f", variable '{variable}'" if variable else "")
        super().__init__(f"{where}: {message}")


class ViewerError(SuspensionError):
    """The viewer cannot build, serve or write a scene (bad input, busy port, bad path)."""


class ExecutionError(SuspensionError):
    """Parallel execution failed: a bad executor option, an unreachable Dask scheduler,
    workers lost more often than the retry budget allows, or chunk results that do not
    account for every chunk exactly once (:mod:`macpherson.execution.parallel`)."""


class OutputPathError(SuspensionError, ValueError):
    """An output path cannot be written: empty, a directory where a file is wanted (or a file
    where a folder is wanted), a device, FIFO or socket, a parent that is not a writable
    folder, a read-only or pseudo file system (``/proc``, ``/sys``), or the write itself
    failed (disk full...). Raised before any computation by
    :func:`macpherson.output.io.check_output_path` and
    :func:`macpherson.output.io.check_output_dir`.

    Attributes:
        path: The output path as given.
        option: The command-line option that named it (e.g. ``"--json"``), if any.
        reason: The message without the path.
    """

    def __init__(self, message: str, *, path: str, option: str | None = None):
        self.reason = message
        self.path = str(path)
        self.option = option
        shown = self.path if self.path.strip() else repr(self.path)
        super().__init__(f"{option + ' ' if option else ''}{shown}: {message}")


class OutputValueError(SuspensionError, ValueError):
    """A result cannot be written as asked, e.g. an infinite number in a JSON file (JSON has
    no infinity).

    Attributes:
        path: The output file.
        where: Location of the value in the document, e.g. ``"$.toe.band_deg"``.
    """

    def __init__(self, message: str, *, path: str, where: str | None = None):
        self.path = str(path)
        self.where = where
        super().__init__(f"{self.path}" + (f", {where}" if where else "") + f": {message}")
