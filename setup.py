"""The compiled parts of the Python package, built by the build backend (the rest of the
configuration is in pyproject.toml):

- the master's communication step (cosim/step_kernel.c) as golfsim.cosim._step_kernel, a plain
  shared library that cosim/native.py loads through ctypes (optional: without a compiler the master
  steps in Python);
- the MCAP logger's helpers (cosim/log_kernel.c: the chunk's gather, the quaternions, the composed
  messages, the Foxglove scene's and /tf's selections, values, batches and trail) as
  golfsim.cosim._log_kernel, loaded the same way (optional: without it the logger's Python path);
- in a wheel (not in an editable install), every component model built into an FMU for the wheel's
  platform, shipped as golfsim/fmus/prebuilt/<model>.fmu with the content hash of its sources, so an
  installed golfsim runs without a C compiler (golfsim.fmus.build uses a prebuilt FMU whose hash
  matches the installed sources, and builds into the user cache otherwise).
"""
import hashlib
import importlib.util
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
SOURCE = "cosim/step_kernel.c"
SHA = hashlib.sha256(HERE.joinpath(SOURCE).read_bytes()).hexdigest()
LOG_SOURCE = "cosim/log_kernel.c"
LOG_SHA = hashlib.sha256(HERE.joinpath(LOG_SOURCE).read_bytes()).hexdigest()
#: the compiled parts' flags (-ffp-contract=off: no fused multiply-adds, so their arithmetic is
#: bit-identical to the Python references)
FLAGS = ["-O2", "-std=c99", "-D_DEFAULT_SOURCE", "-ffp-contract=off", "-fvisibility=hidden", "-Wall", "-Wextra"]


class build_py_with_fmus(build_py):
    """build_py, then the FMUs into the built package (a wheel's golfsim/fmus/prebuilt/)."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):      # a checkout builds its FMUs into fmus/build/ on use
            return
        spec = importlib.util.spec_from_file_location("_golfsim_fmus_build", HERE / "fmus" / "build.py")
        build = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = build          # its dataclasses look their module up
        spec.loader.exec_module(build)
        out = Path(self.build_lib) / "golfsim" / "fmus" / build.PREBUILT_DIRNAME
        build.build_all(out, force=True)
        for stat_stamp in out.glob("*.inputs.json"):    # the source checkout's paths and times: not shipped
            stat_stamp.unlink()
        for lock in out.glob(".*.lock"):
            lock.unlink()


setup(cmdclass={"build_py": build_py_with_fmus}, ext_modules=[
    Extension("golfsim.cosim._step_kernel", [SOURCE], define_macros=[("CS_SOURCE_SHA256", f'"{SHA}"')],
              extra_compile_args=FLAGS, optional=True),
    Extension("golfsim.cosim._log_kernel", [LOG_SOURCE], define_macros=[("LK_SOURCE_SHA256", f'"{LOG_SHA}"')],
              extra_compile_args=FLAGS, optional=True)])
