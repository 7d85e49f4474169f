from setuptools import find_packages, setup

package_name = 'hcs_drivers'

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
    description='CAN driver nodes (MRU, winch sensors, servo valve) and their frame assemblers.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'mru_driver=hcs_drivers.nodes.mru_driver:main',
        'winch_sensor_driver=hcs_drivers.nodes.winch_sensor_driver:main',
        'servo_driver=hcs_drivers.nodes.servo_driver:main',
    ]},
)
