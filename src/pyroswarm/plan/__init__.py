"""Plan: one slot's drone assignment (MIP, MIP+CCRO, Benders, GA, greedy), one contract, one validator.

Never imports torch: the predictor arrives as a numpy LP epigraph (`pyroswarm.predict.export`).
"""
