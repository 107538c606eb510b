"""The test suite (``pytest -q test``): a package, so tests import their shared helpers
package-relative (``from .reference import ...``) and benchmarks reach them as
``test.ros.ros_procs`` etc., with no ``sys.path`` edits."""
