"""Error types. Every error a user can cause is a :class:`SjenaError`; the CLI prints its message
as one line on stderr and exits with status 2."""


class SjenaError(Exception):
    """A problem with the user's input or environment, with a message that says how to fix it."""


class InputError(SjenaError, ValueError):
    """Bad argument: wrong shape, dtype, range, NaN, unknown name."""


class GPUError(SjenaError, RuntimeError):
    """No usable OpenGL driver, or a request beyond the GPU's limits."""


class OutputError(SjenaError, OSError):
    """An output file cannot be written."""
