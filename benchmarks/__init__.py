"""The benchmarks of `make bench` (run by benchmarks.__main__).

Every benchmark process runs its BLAS and OpenMP libraries single-threaded, set here, before
any of them is loaded. Starting a dask LocalCluster (sweep_scaling) sets these variables in
this process too (distributed's nanny pre-spawn-environ, for its workers), so libraries
loaded after it (scipy's OpenBLAS) would otherwise run with other settings than in a module
run alone, and the scipy baseline would not take the same steps in both (its LU
factorisations round differently with OpenBLAS's thread count).
"""
import os

os.environ.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
