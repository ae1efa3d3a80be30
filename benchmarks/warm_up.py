"""What the benchmark scripts share: the time of a first short run, excluded from their figures."""
import time

from hdhils.cycles import load_cycle


def warm_up_s(simulate, ps) -> float:
    """Seconds of a 2 s run on the start of JE05: compiling the kernel, or loading it from the cache."""
    cycle = load_cycle("je05")
    t0 = time.perf_counter()
    simulate(ps, cycle.time_s[:3], cycle.speed_kmh[:3])
    return time.perf_counter() - t0
