from setuptools import find_packages, setup

package_name = 'cpf_core'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'cpf_core': ['scenarios/*.yaml']},
    include_package_data=True,
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/scenarios', ['cpf_core/scenarios/paper.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='CPF maintainers',
    maintainer_email='cpf-maintainers@example.com',
    description='Core library: scenario, paths, speed profile, formation, graph, geometry, CDR codec '
                '(pure); QoS, spin and message conversions in cpf_core.ros.',
    license='Apache-2.0',
    tests_require=['pytest'],
)
