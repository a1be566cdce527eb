"""nav2_bringup's ``localization_launch.py`` with sievemcl as ``amcl``: map_server, sievemcl's
amcl and the localization lifecycle manager (bond kept: nav2's ``bond_timeout``, 4 s).

    ros2 launch sievemcl_ros localization_launch.py map:=/path/map.yaml \\
        params_file:=/path/nav2_params.yaml use_sim_time:=false

It takes nav2's arguments (``namespace``, ``map``, ``use_sim_time``, ``autostart``,
``params_file``, ``use_composition``, ``container_name``, ``use_respawn``, ``log_level``);
``use_composition:=True`` is refused with a message saying why (a Python node is no C++
component; ``sievemcl_ros.bringup.COMPOSITION_REFUSED``). The nodes are
``sievemcl_ros.bringup.localization_nodes``'s, which the tests check.
"""

from launch.actions import DeclareLaunchArgument, GroupAction, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node, PushRosNamespace

from launch import LaunchDescription
from sievemcl_ros.bringup import localization_nodes, parse_bool

ARGUMENTS = [
    ("namespace", "", "Top-level namespace"),
    ("map", "", "Full path to the map yaml file to load (empty: the parameter file's)"),
    ("use_sim_time", "false", "Use simulation (Gazebo) clock if true"),
    ("autostart", "true", "Automatically start up the localization stack"),
    ("params_file", "", "Full path to the ROS 2 parameters file for all launched nodes"),
    ("use_composition", "False", "Refused: sievemcl's amcl is a Python node"),
    ("container_name", "nav2_container", "Unused: no composition"),
    ("use_respawn", "False", "Respawn a node that crashes"),
    ("log_level", "info", "Log level"),
]


def _nodes(context, *args, **kwargs):
    def get(name):
        return LaunchConfiguration(name).perform(context)

    params_file = get("params_file")
    if not params_file:
        raise RuntimeError("sievemcl_ros: params_file:=... is required (a nav2 parameter file)")
    namespace = get("namespace")
    try:  # nav2's own rewriting of the file's node names under the namespace, where present
        from nav2_common.launch import RewrittenYaml

        params = RewrittenYaml(
            source_file=params_file, root_key=namespace, param_rewrites={}, convert_types=True
        ).perform(context)
    except ImportError:
        params = params_file
    specs = localization_nodes(
        params_file=params,
        map_yaml=get("map"),
        use_sim_time=parse_bool(get("use_sim_time"), "use_sim_time"),
        autostart=parse_bool(get("autostart"), "autostart"),
        use_respawn=parse_bool(get("use_respawn"), "use_respawn"),
        log_level=get("log_level"),
        use_composition=parse_bool(get("use_composition"), "use_composition"),
    )
    nodes = [
        Node(
            package=s.package,
            executable=s.executable,
            name=s.name,
            output="screen",
            parameters=s.parameters,
            remappings=s.remappings,
            arguments=s.arguments,
            respawn=s.respawn,
            respawn_delay=2.0,
        )
        for s in specs
    ]
    return [GroupAction([PushRosNamespace(namespace), *nodes])]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(n, default_value=d, description=doc) for n, d, doc in ARGUMENTS]
        + [OpaqueFunction(function=_nodes)]
    )
