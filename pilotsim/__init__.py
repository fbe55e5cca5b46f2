"""pilotsim: biodynamic feedthrough (BDFT) and rotorcraft-pilot coupling with musculoskeletal
multibody models built in Exudyn from declarative case files."""

import os as _os

# Single-threaded BLAS/OpenMP: pilotsim's matrices are small (tens to a few hundred coordinates)
# and batches run one process per core, so threaded BLAS only oversubscribes the cores (measured:
# the full-pilot operating point took 40 s instead of 4 s on a loaded 2-core machine). This must
# happen before numpy is imported; set the variables yourself to override.
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_v, "1")

__version__ = "0.1.0"

#: the public API (pilotsim.api), loaded on first use so that ``import pilotsim`` (and the CLI's
#: ``--version``/``--help``) does not import numpy, scipy or Exudyn
__all__ = ["load_case", "check", "inverse", "impedance", "Impedance", "bdft", "reference", "compare",
           "critical_gearing", "read_bdft", "read_impedance", "pose", "__version__"]


def __getattr__(name):
    if name in __all__ and name != "__version__":
        from pilotsim import api

        return getattr(api, name)
    raise AttributeError(f"module 'pilotsim' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
