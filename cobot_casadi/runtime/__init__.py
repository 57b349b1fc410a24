"""Layer 4, runtime: the generated C compiled and called from Python (:mod:`.compiled`: one NumPy API
over the compiled C and the CasADi Functions) and the progress line of long runs (:mod:`.progress`)."""
from .compiled import CompileError, Model, cache_dir, compile_shared, generated_sources
from .progress import Progress

__all__ = ["CompileError", "Model", "Progress", "cache_dir", "compile_shared", "generated_sources"]
