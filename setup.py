# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Build script of the ament_python package ``stewart_platform``.

Console scripts land in ``lib/stewart_platform/`` (see setup.cfg), where
``ros2 run stewart_platform <exe>`` looks for them.
"""
from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = 'stewart_platform'

# One place for every executable: add node executables here as
# '<exe name>': '<module>:<function>'.
EXECUTABLES = {
    'stewart': 'stewart_platform.app.cli:main',
    'kinematics_node': 'stewart_control.kinematics_node:main',
    'controller_node': 'stewart_control.controller_node:main',
    'plant_node': 'stewart_sim.plant_node:main',
    'trajectory_node': 'stewart_control.trajectory_node:main',
    'viz_node': 'stewart_sim.viz_node:main',
    'cueing_node': 'stewart_control.cueing_node:main',
}

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench', 'bench.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
        # presets (*.yaml), the Fast DDS profile, the RViz config and the Foxglove layout
        ('share/' + PACKAGE_NAME + '/config', sorted(glob('config/*.*'))),
        ('share/' + PACKAGE_NAME + '/launch', sorted(glob('launch/*.launch.xml'))),
        ('share/' + PACKAGE_NAME + '/config/cueing', sorted(glob('config/cueing/*.yaml'))),
        ('share/' + PACKAGE_NAME + '/msg_docs', sorted(glob('msg_docs/*.md'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='stewart_platform maintainers',
    maintainer_email='maintainers@stewart-platform.invalid',
    description='Simulator of a hydraulic Stewart platform with ROS 2 nodes.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            f'{name} = {target}' for name, target in EXECUTABLES.items()
        ],
    },
)
