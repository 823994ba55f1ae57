"""Benchmarks of a source checkout, run from the repository root as modules.

    python -m bench.geometry        # load, tessellate, BVH, ray casting
    python -m bench.spectral        # relight, measured BRDF versus Phong, peak memory
    python -m bench.wiener_accuracy # Wiener estimation accuracy
    python -m bench.display         # display conversion
    python -m bench.rig             # simulated acquisition time
    python -m bench.closed_loop     # measured table versus the ground truth
    python -m bench.gil_gaps        # GIL stalls during tessellation and BVH build
    python -m bench.accuracy.run    # speed versus accuracy (``spectracad bench``)

Not installed with the package: the benchmarks read ``tests/`` and ``resources/`` and write
``bench/results/`` and ``docs/bench/`` of the checkout.
"""
