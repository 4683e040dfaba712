"""ament_python setup for hydro_sync_nodes (also installable with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hydro_sync_nodes'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, f'{PACKAGE}.*']),
    package_data={PACKAGE: ['evaluation/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config/scenarios', glob('config/scenarios/*.yaml')),
        (f'share/{PACKAGE}/config/topologies', glob('config/topologies/*.yaml')),
        (f'share/{PACKAGE}/interfaces_doc', glob('interfaces_doc/*.md')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hydro_sync_nodes maintainers',
    maintainer_email='maintainers@hydro-sync.invalid',
    description='Simulation, distributed control and scoring of synchronized hydraulic multi-arm robots.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'hydrosync = hydro_sync_nodes.cli.main:main',
            'hydrosync_leader = hydro_sync_nodes.nodes.leader:main',
            'hydrosync_follower = hydro_sync_nodes.nodes.follower:main',
            'hydrosync_composed = hydro_sync_nodes.nodes.composed:main',
            'hydrosync_plant = hydro_sync_nodes.nodes.plant:main',
            'hydrosync_recorder = hydro_sync_nodes.nodes.recorder:main',
        ],
    },
)
