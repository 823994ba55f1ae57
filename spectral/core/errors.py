"""Exceptions and warnings of the ``spectral`` package."""


class SpectralError(ValueError):
    """Bad spectral input: wrong grid, shape, domain or file content."""


class SpectralWarning(UserWarning):
    """A result is usable but approximated (extrapolated, ill-conditioned, clipped)."""
