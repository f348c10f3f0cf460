# Example programs (they may do I/O; the library never does).
