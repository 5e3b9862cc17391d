from setuptools import find_packages, setup

package_name = 'picker_control'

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
    description='Local control nodes: arm visual servo (Pick action server) and gripper trigger.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'arm_servo = picker_control.arm_servo_node:main',
            'gripper = picker_control.gripper_node:main',
        ],
    },
)
