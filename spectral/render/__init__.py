"""Rendering band images: shading (``shade``), relighting (``relight``), compiled kernels."""
