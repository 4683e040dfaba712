"""Follower controllers (pure numpy) and their registry."""
from .base import Controller, label_of
from .registry import CONTROLLERS, default_controllers, make_controller, make_params, register

__all__ = ['CONTROLLERS', 'Controller', 'default_controllers', 'label_of', 'make_controller', 'make_params', 'register']
