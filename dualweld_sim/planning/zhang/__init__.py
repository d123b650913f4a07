"""The coordinated pass of the Zhang & Ouyang cell, planned in named steps.

``context`` resolves the scene into the quantities the steps read (``PassContext``), ``tracks``
chooses r1's branch and r2's tracks, ``clearance`` probes tracks and joint-space moves,
``retreats`` lists where r1 may wait while r2 moves, ``failure`` says why planning stopped and
``assembly`` strings the segments together. ``planning.zhang_pass.plan_pass`` runs them.
"""
