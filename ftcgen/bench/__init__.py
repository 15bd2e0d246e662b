"""The test bench: the generated C compiled with cffi, a NumPy reference and a simulated plant."""
