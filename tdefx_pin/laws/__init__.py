"""The built-in control laws as engine kernels: each written once, over float64 arrays.

A law module holds ``pack`` (gains and state laid out in one array) and ``law(buf, meas,
out)``, the law's step on the measurement block (see :mod:`tdefx_pin.engine.workspace`); the
:class:`~tdefx_pin.controllers.Controller` classes around them hold the parameters.
"""
