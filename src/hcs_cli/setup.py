from setuptools import find_packages, setup

package_name = 'hcs_cli'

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
    description='hcs: one console command whose verbs mirror ros2cli.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'hcs=hcs_cli.main:main',
    ]},
)
