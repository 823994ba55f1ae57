"""Image files: sRGB/16-bit PNG, band and signal TIFFs, spectral OpenEXR."""
