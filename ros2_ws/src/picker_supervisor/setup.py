from setuptools import find_packages, setup

package_name = 'picker_supervisor'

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
    maintainer='Global-Local Picker developers',
    maintainer_email='picker@example.org',
    description='Supervisor: starts the graph\'s node processes, respawns them, reports deaths and restarts.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'supervisor = picker_supervisor.supervisor_node:main',
        ],
    },
)
