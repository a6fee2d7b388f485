# The granular_drag Python package (python/granular_drag): installed by
# catkin_python_setup() (CMakeLists.txt); in the devel space after
# `source devel/setup.bash`, next to the generated granular_drag.msg / .srv.
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["granular_drag"], package_dir={"": "python"}))
