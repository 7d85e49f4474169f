from setuptools import find_packages, setup

package_name = 'hcs_ga_tuner'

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
    description='Improved genetic algorithm (Sun et al. 4.2) and the asynchronous online PID tuner.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'tuner=hcs_ga_tuner.node:main',
    ]},
)
