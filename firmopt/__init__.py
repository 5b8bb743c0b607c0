"""firmopt: dexterous grasp synthesis and certification under friction uncertainty."""
