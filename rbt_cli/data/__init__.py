"""Shipped data: the ltm/ and scenarios/ folders of the repository, mapped here in the wheel."""
