"""Tests of live data: followed recordings, sensors on the network, online phases and predictions."""
