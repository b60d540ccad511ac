"""The ankle-compensation walking controller (paper Sec. III-B, Fig. 12): plain classes that
take a hardware-like :class:`~exostab.control.sensors.SensorReading` and return joint torques,
with no knowledge of the simulator."""
