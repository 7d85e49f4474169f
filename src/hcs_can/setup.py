from setuptools import find_packages, setup

package_name = 'hcs_can'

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
    description='CAN codec over the DBC, bus supervision; sim/: the loopback relay and its python-can plugins.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [],
        # python-can's interface plugins: the simulation CAN server's per-client bus
        'can.interface': ['filtered_virtual = hcs_can.sim.filtered_virtual:FilteredVirtualBus'],
    },
)
