"""The paper's Sec. IV-D/E experiments in simulation (`make paper`, python -m paper.reproduce)."""
