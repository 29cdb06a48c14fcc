"""Toy FMU sources for the tests of ``uvms_fmu.fmi`` and ``uvms_fmu.cosim.master``.

* ``toy_mass.py``   -- stateful point mass, m x'' = F (exact for a force held over the step).
* ``toy_spring.py`` -- stateless spring-damper coupling with direct feedthrough,
  F = k (x2 - x1) + c (v2 - v1).
* ``build_toys.py`` -- builds them (bundling ``uvms_fmu``) and the system spec.
"""
