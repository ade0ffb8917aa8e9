# MultiPart / x-MP-II monopod toolkit runtime (never imports SymPy).
__version__ = "0.1.0"
