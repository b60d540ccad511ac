"""The random stream of each reality-gap effect.

Every effect draws from its own numpy stream, ``default_rng([seed, stream])`` (the sensor model:
``[seed, stream, 0]`` for the noise, ``[seed, stream, 1]`` for the biases), so switching one
effect on or off leaves the other effects' draws unchanged. The numbers live in their own module
because both :mod:`~exostab.sim.reality_gap.sampling` and
:mod:`~exostab.sim.reality_gap.sensor_model` draw from them, and the first imports the second.
"""

# One independent random stream per effect: [seed, stream]. Fixed forever: a new effect takes the
# next number, so adding it does not change the existing effects' draws.
_STREAM_FLEX, _STREAM_MASS, _STREAM_CONTACT, _STREAM_TERRAIN, _STREAM_SENSORS, _STREAM_DELAY = range(6)
