"""
The cyclic garbage collector paused while an offline loop runs, as ``timeit`` does.

An offline closed loop allocates a few tuples of floats each step and keeps them (its
rows). None of them makes a reference cycle, so reference counting frees whatever the loop
drops; the cyclic collector's passes only walk the growing rows again and again. Paused,
a 60 s run of the ellipse at 100 Hz took 4 to 8 % less time here.
"""

import functools
import gc

__all__ = ["collector_paused"]


def collector_paused(function):
    """
    Return ``function`` run with the cyclic garbage collector paused.

    The collector is paused only if it was running, and it is resumed however the call
    ends. It is one switch for the whole process: while one thread runs such a call,
    cycles made by other threads wait for it to end to be collected; a caller that
    paused the collector itself finds it still paused after the call.
    """
    @functools.wraps(function)
    def paused(*args, **kwargs):
        running = gc.isenabled()
        if running:
            gc.disable()
        try:
            return function(*args, **kwargs)
        finally:
            if running:
                gc.enable()
    return paused
