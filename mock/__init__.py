"""A simulated Crazyflie that speaks real CRTP over cflib's UDP link (udp://127.0.0.1:19850)."""
