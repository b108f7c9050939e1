from setuptools import find_packages, setup

package_name = 'cpf_tools'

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
    maintainer='CPF maintainers',
    maintainer_email='cpf-maintainers@example.com',
    description='Tools around a CPF run: recorder, live monitor, topic echo and list, bag metrics and '
                'figures, and the single-process closed loop (no ROS).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'record = cpf_tools.record:main',
            'monitor = cpf_tools.monitor:main',
            'bagmetrics = cpf_tools.bagmetrics:main',
            'plot = cpf_tools.plot:main',
            'single_process = cpf_tools.measured_loop:main',
            'echo = cpf_tools.echo:main',
            'topics = cpf_tools.topics:main',
            'gust = cpf_tools.gust:main',
            'sweep = cpf_tools.sweep:main',
        ],
    },
)
