"""The studies behind the CLI's study commands: ``reproduce``, ``compare``, ``delays``
(:mod:`.delay_conditions`), ``sweep`` (+ figures), ``calibrate``, the source's published
numbers (:mod:`.reference`), the design cache and the simulated delay bound.

Importing this package imports no module of it.
"""
