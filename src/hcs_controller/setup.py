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
    description='Heave-compensation PID controller, safety state machine and CAN drivers.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'controller=hcs_controller.nodes.controller_node:main',
        'mru_driver=hcs_controller.nodes.mru_driver:main',
        'winch_sensor_driver=hcs_controller.nodes.winch_sensor_driver:main',
        'servo_driver=hcs_controller.nodes.servo_driver:main',
        'single_process=hcs_controller.nodes.single_process:main',
        'mode_client=hcs_controller.nodes.mode_client:main',
    ]},
)
