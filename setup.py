"""ament_python package definition for nav_subgoal."""
from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'nav_subgoal'


def _tree(src: str) -> list:
    """List (install_dir, files) pairs for every folder below src, for data_files."""
    pairs = []
    for folder, _dirs, files in os.walk(src):
        paths = [os.path.join(folder, f) for f in sorted(files)]
        if paths:
            pairs.append((os.path.join('share', package_name, folder), paths))
    return pairs


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        *_tree('config'),
        *_tree('bags'),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='nav_subgoal developers',
    maintainer_email='dev@nav-subgoal.invalid',
    description='Sensor-based subgoal planner (Zuo and Chen) for a disc robot with a 2D laser.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'nav-subgoal = nav_subgoal.cli:main',
            'planner_node = nav_subgoal.ros.planner_node:main',
            'fake_laser_node = nav_subgoal.ros.fake_laser_node:main',
        ],
    },
)
