"""Relative-orbit dynamics: constants, elements, qnsROE, STM, control/RTN maps, truth."""
