# Read the Docs: the site of docs/ (the same build as CI's, tests/test_sphinx_docs.py)
version: 2

build:
  os: ubuntu-24.04
  tools:
    python: "3.11"

python:
  install:
    - method: pip
      path: .
      extra_requirements:
        - test

sphinx:
  configuration: docs/conf.py
  fail_on_warning: true
