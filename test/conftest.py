"""Test configuration: make the test folder's helpers importable."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
