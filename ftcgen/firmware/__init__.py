"""Firmware grade: takes generated C and gives evidence that it runs on a microcontroller.
It cross-compiles for Cortex-M4F, measures flash, RAM and stack, runs the controller
processor-in-the-loop on QEMU (instruction counts per step), fuzzes it under sanitizers,
runs cppcheck's MISRA addon and ``gcc -fanalyzer``, and writes ``ftcgen report``. The C
harness it links against lives in the top-level ``firmware/`` folder (shipped in the wheel).
"""
