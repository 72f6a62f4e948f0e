"""Evaluation: figures and tables of the method's outputs."""
