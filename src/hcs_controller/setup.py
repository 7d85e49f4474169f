from setuptools import find_packages, setup

package_name = 'hcs_controller'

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
    description='Heave-compensation control law (PID eq. 15, feedforward), safety state machine, controller node.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'controller=hcs_controller.nodes.controller_node:main',
        'single_process=hcs_controller.nodes.single_process:main',
    ]},
)
