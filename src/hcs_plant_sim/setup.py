from setuptools import find_packages, setup

package_name = 'hcs_plant_sim'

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
    description='Wave-driven floating-crane plant simulation (Sun et al.) with emulated CAN devices.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'plant_sim=hcs_plant_sim.node:main',
    ]},
)
