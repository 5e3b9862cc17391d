from setuptools import find_packages, setup

package_name = 'picker_viz'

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
    description='robot_description, MarkerArrays and the Foxglove live view.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'robot_description = picker_viz.robot_description_node:main',
            'markers = picker_viz.markers_node:main',
            'foxglove_bridge = picker_viz.foxglove_bridge_node:main',
        ],
    },
)
