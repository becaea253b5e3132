"""Test support: real processes, an isolated DDS domain and bounded waits."""
