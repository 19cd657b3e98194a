"""The loop that owns time: headless runs (lockstep, as fast as the CPU allows) and the
console's paced loop."""
