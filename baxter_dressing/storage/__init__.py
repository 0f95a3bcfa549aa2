# SPDX-License-Identifier: Apache-2.0
"""Persistent storage: the constraint knowledge base in SQLite."""
