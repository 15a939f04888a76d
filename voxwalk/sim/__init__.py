"""PyBullet: worlds from scenes, the head cameras, the humanoid, contact and fall monitors."""
