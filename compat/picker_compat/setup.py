from setuptools import find_packages, setup

package_name = 'picker_compat'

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
    description='What a pip-only ROS 2 Jazzy install lacks: a fallback ros2 CLI.',
    license='Apache-2.0',
)
