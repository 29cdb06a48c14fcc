"""Generic FMI 2.0 side of ``uvms_fmu``: variable tables, the pythonfmu base slave, the builder.

Import the submodules directly (``uvms_fmu.fmi.interface``, ``uvms_fmu.fmi.slave``,
``uvms_fmu.fmi.build``): this package ``__init__`` imports nothing so that the FMUs, which
bundle ``interface`` and ``slave`` but not ``build``, stay light.
"""
