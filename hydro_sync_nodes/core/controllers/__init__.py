"""Follower controllers (pure numpy) and their registry."""
from .base import Controller
from .registry import CONTROLLERS, make_controller, make_params, register

__all__ = ['CONTROLLERS', 'Controller', 'make_controller', 'make_params', 'register']
