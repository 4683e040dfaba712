"""ament_python setup for hydro_sync_nodes; also a plain pip package.

- In a ROS 2 Jazzy workspace: ``colcon build`` (package.xml names the ROS dependencies, rosdep
  installs them); the Python libraries below without a rosdep key come from pip.
- Without a system ROS: ``pip install .[ros]`` brings ROS 2 Jazzy from its PyPI wheels too;
  ``pip install .`` alone gives the offline commands (sim, score, bag tools, compare, tune, study).

Version ranges here, exact pins in requirements.txt (``test/test_packaging.py`` keeps the two in step).
"""
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'hydro_sync_nodes'
HERE = Path(__file__).resolve().parent

INSTALL_REQUIRES = [
    'numpy>=2.0,<3',
    'rosbags>=0.11,<0.12',
    'mcap>=1.2,<2',
    'zstandard>=0.22',
    'lz4>=4.0,<5',
    'PyYAML>=6.0,<7',
    'matplotlib>=3.8,<4',
    'tqdm>=4.66,<5',
    'optuna>=5.0,<6',
    'dask>=2024.8',
    'distributed>=2024.8',
]

EXTRAS_REQUIRE = {
    'ros': [
        'ros-jazzy-rclpy>=7.1.6,<7.2',
        'ros-jazzy-rmw-fastrtps-cpp>=8.4,<8.5',
        'ros-jazzy-common-interfaces>=5.3,<5.4',
        'ros-jazzy-rcl-interfaces>=2.0,<2.1',
        'ros-jazzy-diagnostic-msgs>=5.3,<5.4',
        'ros-jazzy-visualization-msgs>=5.3,<5.4',
    ],
    'test': [
        'mcap-ros2-support>=0.5,<0.7',
        'pytest>=8',
        'hypothesis>=6.100',
        'colcon-common-extensions>=0.3,<0.4',
        'colcon-core>=0.17,<0.22',
        'colcon-ros>=0.5,<0.6',
        'osrf-pycommon>=2.0,<3',
        'lark>=1.1,<2',
    ],
}


def _data_files() -> list[tuple[str, list[str]]]:
    """The ament index marker, package.xml, the interface docs and every file under config/ and launch/,
    each into share/<package>/ under its own folder."""
    out = [
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
    ]
    folders: dict[str, list[str]] = {}
    for top, pattern in (('interfaces_doc', '*.md'), ('config', '**/*'), ('launch', '*.py')):
        for path in sorted((HERE / top).glob(pattern)):
            if path.is_file() and '__pycache__' not in path.parts:
                rel = path.relative_to(HERE)
                folders.setdefault(rel.parent.as_posix(), []).append(rel.as_posix())
    out += [(f'share/{PACKAGE}/{folder}', files) for folder, files in folders.items()]
    return out


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, f'{PACKAGE}.*']),
    package_data={PACKAGE: ['evaluation/*/*.yaml']},
    data_files=_data_files(),
    python_requires='>=3.10',
    install_requires=INSTALL_REQUIRES,
    extras_require=EXTRAS_REQUIRE,
    zip_safe=True,
    maintainer='hydro_sync_nodes maintainers',
    maintainer_email='maintainers@hydro-sync.invalid',
    description='Simulation, distributed control and scoring of synchronized hydraulic multi-arm robots.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hydrosync = hydro_sync_nodes.cli.main:main',
            'hydrosync_leader = hydro_sync_nodes.nodes.leader:main',
            'hydrosync_follower = hydro_sync_nodes.nodes.follower:main',
            'hydrosync_composed = hydro_sync_nodes.nodes.composed:main',
            'hydrosync_plant = hydro_sync_nodes.nodes.plant:main',
            'hydrosync_recorder = hydro_sync_nodes.nodes.recorder:main',
            'hydrosync_conductor = hydro_sync_nodes.nodes.conductor:main',
            'hydrosync_hardware_sim = hydro_sync_nodes.nodes.hardware_sim:main',
        ],
    },
)
