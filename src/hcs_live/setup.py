from setuptools import find_packages, setup

package_name = 'hcs_live'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['web/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    description='Foxglove WebSocket bridge and operator page for the hcs graph.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'foxglove_bridge=hcs_live.bridge_node:main',
    ]},
)
