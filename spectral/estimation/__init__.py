"""From camera signals to spectra: band models (H), priors, estimators (G), VMSC; band data in ``data/``."""
