# Binder (repo2docker): a Python with pybullet wheels (3.11), and Node.js for building the widgets'
# front ends (three.js from the npm registry) when the package is installed in postBuild.
name: puppeteering-workbench
channels:
  - conda-forge
dependencies:
  - python=3.11
  - nodejs>=20
  - pip
