"""Batch simulation: many vessels in one compiled loop, and throughput measurement."""

from usv_salvage.batch.simulate import (
    STATUS_NAMES,
    BatchResult,
    signal_row,
    signal_table,
    simulate_batch,
    simulate_compiled,
)
from usv_salvage.batch.throughput import (
    measure_batch_throughput,
    measure_sim_throughput,
    varied_inputs,
)

__all__ = [
    "STATUS_NAMES",
    "BatchResult",
    "measure_batch_throughput",
    "measure_sim_throughput",
    "signal_row",
    "signal_table",
    "simulate_batch",
    "simulate_compiled",
    "varied_inputs",
]
