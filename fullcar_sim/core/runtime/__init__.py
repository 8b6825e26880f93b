"""How a real-time loop keeps its time: timing statistics and stall sampling."""
