"""The one parameter schema of the package, and what reads it.

* :mod:`.param`: what a parameter is (types, node names, :class:`Param`, ParameterError);
* :mod:`.schema`: the table (``SCHEMA``, ``BY_NAME``, defaults, which node declares what);
* :mod:`.rules`: the rules between parameters and :func:`validate`;
* :mod:`.presets`: YAML presets, ``--set`` values, :func:`load`;
* :mod:`.gains`: the robot-specific gains of ``robot.gains: derived`` on a set;
* :mod:`.derived`: values derived from a set (compute delay, plausible speeds, S* levels,
  the effective nominal form).

No rclpy here: the ROS descriptor is built in ``arnnedvsc_ros.nodes.ros_params``. Every name
is re-exported, so ``from arnnedvsc_ros.params import X`` and ``params.X`` read as before.
"""

from arnnedvsc_ros.core.law.dvsc import gamma_of, s_star
from arnnedvsc_ros.core.law.surface import schur_roots
from arnnedvsc_ros.params.derived import (
    PLAUSIBLE_SPEED_FACTOR,
    compute_delay_of,
    learned_preview_of,
    nominal_form_of,
    plausible_body_rates,
    plausible_wheel_rate,
    surface_lines,
)
from arnnedvsc_ros.params.gains import derived_of, overridden, scales_of, with_derived_gains
from arnnedvsc_ros.params.param import (
    ALL_NODES,
    BOOL,
    CTRL,
    DOUBLE,
    DOUBLES,
    FAKE,
    INT,
    ODOMETRY,
    PLANT,
    REC,
    ROBOT,
    STR,
    STRS,
    TRAJ,
    USES,
    WATCHDOG,
    Param,
    ParameterError,
)
from arnnedvsc_ros.params.presets import (
    StrictLoader,
    flatten,
    load,
    load_yaml,
    parse_set,
    read_preset,
    read_yaml_mapping,
    section_nodes,
    to_preset,
)
from arnnedvsc_ros.params.rules import MAX_STEPS, validate
from arnnedvsc_ros.params.schema import (
    BY_NAME,
    SCHEMA,
    declared_by,
    defaults,
    for_node,
    markdown_table,
)

__all__ = [
    "ALL_NODES", "BOOL", "BY_NAME", "CTRL", "DOUBLE", "DOUBLES", "FAKE", "INT", "MAX_STEPS",
    "ODOMETRY", "PLANT", "PLAUSIBLE_SPEED_FACTOR", "REC", "ROBOT", "SCHEMA", "STR", "STRS",
    "TRAJ", "USES", "WATCHDOG", "Param", "ParameterError", "StrictLoader", "compute_delay_of",
    "declared_by", "defaults", "derived_of", "flatten", "for_node", "gamma_of",
    "learned_preview_of", "load", "load_yaml", "markdown_table", "nominal_form_of",
    "overridden", "parse_set", "plausible_body_rates",
    "plausible_wheel_rate", "read_preset", "read_yaml_mapping", "s_star", "scales_of",
    "schur_roots", "section_nodes", "surface_lines", "to_preset", "validate",
    "with_derived_gains",
]
