"""Exceptions and warnings of the ``spectral`` package."""


class SpectralError(ValueError):
    """Bad spectral input: wrong grid, shape, domain or file content."""


class SpectralWarning(UserWarning):
    """A result is usable but approximated (extrapolated, ill-conditioned, clipped)."""


class SpectralWriteError(SpectralError):
    """A file could not be written (full disk, read-only folder); nothing was left under
    its name. Also an ``OSError`` in spirit, but kept a SpectralError for callers that
    catch those."""
