from setuptools import find_packages, setup

package_name = 'picker_eval'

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
    description='Evaluation and run control: bag analysis and reports, benchmarks, harvest runs, calibration.',
    license='Apache-2.0',
)
