# Binder (repo2docker): Python 3.11 (any of 3.10 to 3.13 would do: the default dance travels with the
# project), and Node.js for building the widgets' front ends (three.js from the npm registry) when the
# package is installed in postBuild (without it the build would take Node from a wheel).
name: puppeteering-workbench
channels:
  - conda-forge
dependencies:
  - python=3.11
  - nodejs>=20
  - pip
