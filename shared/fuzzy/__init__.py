"""Mamdani fuzzy inference with MATLAB's defaults, in float and in fixed point.

    terms.py        membership functions (trimf, trapmf) on a variable's universe
    system.py       variables, rules, and the float inference with two defuzzifiers
    engine_fixed.py the same inference compiled to integers (Q15 grades, SPAN_U positions)
    fis.py          MATLAB .fis import and export (Mamdani subset)
"""
