"""Wave-driven floating-crane plant simulation (Sun et al.) with emulated CAN devices."""
