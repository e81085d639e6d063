"""What every non-stdlib, non-heli_* import of the packages is, read by test_declared_deps.py.

``IMPORTS``: import name (top-level, or dotted where the top level is a namespace) ->
``(rosdep key, PyPI distribution)``.

* A ROS 2 package: its rosdep key is its package name and its PyPI distribution ``None``: it is
  declared in package.xml only (here its ``ros-jazzy-*`` wheel is pinned in requirements.txt).
* A PyPI library: the rosdep key of ros/rosdistro's ``rosdep/python.yaml``, or ``None`` where
  that file has none (neither ``python3-<name>`` nor ``python3-<name>-pip``): the package.xml
  then says so in a comment ``<!-- no rosdep key: DIST ... -->``. The PyPI distribution goes into
  setup.py's ``install_requires`` without a version: the pins stay in requirements.txt.

The keys were looked up on 2026-12-20 in a stored copy of rosdep/python.yaml; two of them do
not resolve everywhere there: python3-numba names Ubuntu bionic and focal only (not Jazzy's
noble), python3-ruamel.yaml names Debian up to buster only (not bookworm).

A new import fails the test until it is classified here.
"""

IMPORTS: dict[str, tuple[str | None, str | None]] = {
    # ROS 2 packages (rosdep key = package name; package.xml only)
    'ament_index_python': ('ament_index_python', None),
    'builtin_interfaces': ('builtin_interfaces', None),
    'geometry_msgs': ('geometry_msgs', None),
    'rcl_interfaces': ('rcl_interfaces', None),
    'rclpy': ('rclpy', None),
    'rosgraph_msgs': ('rosgraph_msgs', None),
    'sensor_msgs': ('sensor_msgs', None),
    'std_msgs': ('std_msgs', None),
    'visualization_msgs': ('visualization_msgs', None),
    # PyPI libraries (rosdep key as in rosdistro's rosdep/python.yaml, PyPI distribution)
    'distributed': (None, 'distributed'),  # no python3-distributed, python3-dask (or -pip) key
    'matplotlib': ('python3-matplotlib', 'matplotlib'),
    'numba': ('python3-numba', 'numba'),
    'numpy': ('python3-numpy', 'numpy'),
    'optuna': (None, 'optuna'),  # no python3-optuna (or -pip) key
    'rosbags': (None, 'rosbags'),  # no python3-rosbags (or -pip) key
    'ruamel.yaml': ('python3-ruamel.yaml', 'ruamel.yaml'),
    'tornado': ('python3-tornado', 'tornado'),
    'yaml': ('python3-yaml', 'PyYAML'),
}

#: Declarations a package needs though none of its modules imports them by name:
#: ``{package: {dependency: why}}``. Every other declaration must be imported.
USED_WITHOUT_IMPORT: dict[str, dict[str, str]] = {
    'heli_experiment': {
        dep: 'runs its executable (runner.py) and composes its node by module name (stack.py)'
        for dep in (
            'heli_sim_node',
            'heli_fault_injector',
            'heli_smc_controller',
            'heli_fdi',
            'heli_record',
        )
    },
    'heli_play': {
        'heli_interfaces': "imports a bag's message classes by type name (player.message_class)",
    },
    'heli_bag': {
        'heli_interfaces': 'reads share/heli_interfaces/msg/*.msg (typestore.py)',
    },
    'heli_record': {
        'heli_interfaces': 'imports the recorded message classes by type name '
        '(recorder._message_class)',
    },
}
