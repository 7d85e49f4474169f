from setuptools import find_packages, setup

package_name = 'hcs_bag'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    description='MCAP recording, playback, crash recovery and run reports for hcs (rosbag2-compatible).',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'recorder=hcs_bag.recorder_node:main',
        'player=hcs_bag.player_node:main',
        'report=hcs_bag.report_cli:main',
        'recover=hcs_bag.recover_cli:main',
    ]},
)
