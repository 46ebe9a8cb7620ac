"""Looking at runs: ``summary`` (a run's observables with their windows), ``export`` (a ParaView time series)
and ``movie`` (an MP4 or GIF of one run or two side by side). They read run directories and import nothing of
the cross-validation.
"""
