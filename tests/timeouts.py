"""How long a test waits for a command before it calls the command hung."""

#: Seconds.  Only a guard against a hang, never a speed test (speed lives in
#: tests/benchmarks/): a quick figure that takes 20 s on a quiet machine took
#: over 180 s on a slow, loaded one (2026-12-18) and must not fail for that.
#: CI's 90 minutes bound the whole suite.
HUNG_S = 1200.0
