"""Public-API name (README): ``app.quality.choose``; the chooser lives in :mod:`app.core.quality`."""

from app.core.quality import QualityChoice, choose

__all__ = ["QualityChoice", "choose"]
