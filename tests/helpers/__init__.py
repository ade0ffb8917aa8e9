"""Shared test helpers: reference solutions, synthetic inputs, the fuzzing strategies. Test
modules import from here, never from each other."""
