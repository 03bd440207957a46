"""From design to hardware: the sampled-data stabiliser as a self-contained C99 library
(``c_library``) and that library loaded back through ctypes (``compiled``), so that the
generated code runs in the non-linear loop in place of the Python controller."""

from .c_library import write_controller_library
from .compiled import CompiledController, build_library

__all__ = ["write_controller_library", "CompiledController", "build_library"]
