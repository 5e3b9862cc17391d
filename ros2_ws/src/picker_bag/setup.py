from setuptools import find_packages, setup

package_name = 'picker_bag'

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
    description='rosbag2 (MCAP) bags: writer, reader, recovery, playback, and the recorder and player nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = picker_bag.recorder_node:main',
            'player = picker_bag.player_node:main',
        ],
    },
)
