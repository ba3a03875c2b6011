"""ament_python build of twolink_dynamics (colcon on a Jazzy install, or pip in a venv)."""

from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'twolink_dynamics'


def tree(folder):
    """data_files entries that install ``folder`` under share/<package>/ keeping its layout."""
    entries = []
    for root, _dirs, files in os.walk(folder):
        if files:
            entries.append((os.path.join('share', PACKAGE, root),
                            [os.path.join(root, f) for f in sorted(files)]))
    return entries


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench', 'bench.*']),
    # The nodes' parameter descriptions (parameter_schema.py reads them next to the code).
    package_data={PACKAGE: ['parameters/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml', 'README.md']),
        ('share/' + PACKAGE + '/config', sorted(glob('config/*.yaml') + glob('config/*.urdf'))),
    ] + tree('config/cases'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='twolink_dynamics maintainers',
    maintainer_email='maintainers@twolink-dynamics.invalid',
    description='Torque feedforward of the JAERI-M 89-219 two-link arm for ROS 2',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'trajectory_node = twolink_dynamics.nodes.trajectory_node:main',
            'dynamics_node = twolink_dynamics.nodes.dynamics_node:main',
            'bag_recorder = twolink_dynamics.nodes.bag_recorder:main',
            'bag_player = twolink_dynamics.nodes.bag_player:main',
            'run_case = twolink_dynamics.tools.run_case:main',
            'bag_tools = twolink_dynamics.tools.bag_tools:main',
            'make_reference_bags = twolink_dynamics.tools.make_reference_bags:main',
            'sim_arm = twolink_dynamics.nodes.sim_arm:main',
            'effort_controller = twolink_dynamics.nodes.effort_controller:main',
            'closed_loop_study = twolink_dynamics.tools.closed_loop_study:main',
            'compare_measured = twolink_dynamics.tools.compare_measured:main',
            'excitation_trajectory = twolink_dynamics.tools.excitation_trajectory:main',
            'check_model = twolink_dynamics.tools.check_model:main',
            'plot_bags = twolink_dynamics.tools.plot_bags:main',
            'report = twolink_dynamics.tools.report:main',
            'write_urdf = twolink_dynamics.tools.write_urdf:main',
            'trajectory_annotator = twolink_dynamics.nodes.trajectory_annotator:main',
            'annotate_trajectory = twolink_dynamics.tools.annotate_trajectory:main',
        ],
    },
)
