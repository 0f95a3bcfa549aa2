# SPDX-License-Identifier: Apache-2.0
"""ament_python package definition for baxter_dressing."""

from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'baxter_dressing'

# Every node: the name `ros2 run baxter_dressing <name>` and the bringup know it by.
NODES = {
    'constraint_kb': 'baxter_dressing.nodes.constraint_kb:main',
    'vision': 'baxter_dressing.nodes.vision:main',
    'skeleton_publisher': 'baxter_dressing.nodes.skeleton_publisher:main',
    'arm_planner': 'baxter_dressing.nodes.arm_planner:main',
    'arm_sim': 'baxter_dressing.nodes.arm_sim:main',
    'executive': 'baxter_dressing.nodes.executive:main',
    'ros2_control_bridge': 'baxter_dressing.nodes.ros2_control_bridge:main',
    'caregiver_web': 'baxter_dressing.nodes.caregiver_web:main',
    'speech': 'baxter_dressing.nodes.speech:main',
}
TOOLS = {
    'dressing_kb': 'baxter_dressing.tools.caregiver:main',
    'dressing_benchmark_planning': 'baxter_dressing.tools.benchmark_planning:main',
    'dressing_episode': 'baxter_dressing.tools.episode:main',
    'dressing_evaluate': 'baxter_dressing.tools.evaluate:main',
    'dressing_benchmark_safety': 'baxter_dressing.tools.benchmark_safety:main',
    'dressing_reachability': 'baxter_dressing.tools.maps:main',
    'dressing_check_driver': 'baxter_dressing.tools.check_driver:main',
    'dressing_record': 'baxter_dressing.tools.record:main',
}


def share(*patterns):
    """Return the files matching the patterns, for data_files."""
    return sorted(path for pattern in patterns for path in glob(pattern) if os.path.isfile(path))


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', share('config/*.yaml') + share('config/*.xml')),
        ('share/' + PACKAGE + '/config/templates', share('config/templates/*.yaml')),
        ('share/' + PACKAGE + '/config/users', share('config/users/*.yaml')),
        ('share/' + PACKAGE + '/urdf', share('urdf/*.urdf')),
        ('share/' + PACKAGE + '/launch', share('launch/*.py')),
        ('share/' + PACKAGE + '/rviz', share('rviz/*.rviz')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='baxter_dressing maintainers',
    maintainer_email='maintainers@users.noreply.baxterdressing.example',
    description='A Baxter arm that helps a person dress, after Klee et al. (2015).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [f'{name} = {target}'
                            for name, target in {**NODES, **TOOLS}.items()],
    },
)
