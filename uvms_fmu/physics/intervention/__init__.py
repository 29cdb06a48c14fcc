"""Intervention layer of issue 11 (numpy only at run time, for use inside FMUs):

* :mod:`.planning` -- joint paths through waypoints under rate/acceleration limits, task-space
  moves by closed-loop damped-least-squares inverse kinematics, manipulability along paths;
* :mod:`.ik` -- :func:`solve_ik` (thesis section 4.1.3 by damped least squares);
* :mod:`.arm_control` -- computed torque on the moving base and PD with gravity/buoyancy
  compensation, torque limits and saturation flags, tuning rule;
* :mod:`.payload` -- grasped object: merged into link 6 or as an end-effector wrench;
* :mod:`.contact` -- Hunt-Crossley / spring-damper contact with regularised friction on the
  seabed and a vertical panel, returning the Orion FMU's ``wrench_ee``;
* :mod:`.config` -- ``data/intervention.toml`` (every number with unit and source).
"""

from uvms_fmu.physics.intervention.config import INTERVENTION_FILE, InterventionParameters, load_intervention

__all__ = ["INTERVENTION_FILE", "InterventionParameters", "load_intervention"]
