"""Firmware grade: takes generated C and gives evidence that it runs on a microcontroller.
It cross-compiles for Cortex-M4F (``toolchain``), measures flash, RAM and stack
(``footprint``), runs the controller processor-in-the-loop on QEMU with instruction
counts per step (``pil``), fuzzes it under sanitizers (``fuzz``), runs cppcheck's MISRA
addon and ``gcc -fanalyzer`` (``staticcheck``), and writes ``ftcgen report`` (``report``).
The C harness it links against lives in the top-level ``firmware/`` folder (shipped in the wheel).
"""
