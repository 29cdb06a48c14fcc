"""uvms_fmu: FMI co-simulation of the Minerva 2 ROV carrying a Schilling Orion 7R arm.

Physics modules (plain numpy functions, thesis equation numbers in their docstrings):
``rotations``, ``vehicle``, ``thrusters``, ``manipulator``, ``mount``, ``trajectory``,
``reference`` (the monolithic UVMS). Frames, symbols and units: docs/glossary.md.
"""

__version__ = "0.1.0"
