"""What the chapters run: one module per chapter, apart from the methods a user calls on their own data.

``kneelib.calibration``, ``kneelib.knee``, ``kneelib.limb`` and ``kneelib.mocap`` hold the methods; the modules
here hold the experiments, Monte Carlo studies and tables that a chapter shows, built on those methods:

* ``wrench``: "Moving a wrench to the knee" (book/wrench.md);
* ``payload``: "Weighing the gripper without a scale" (book/payload.md);
* ``tcp``: "Finding the tool tip" (book/tcp.md);
* ``knee_experiment``: "The experiment" (book/knee_experiment.md);
* ``knee_control``: "Bending the knee under force control" (book/knee_control.md);
* ``digitising``: "Digitising and registration" (book/digitising.md);
* ``acl``: "The ACL through the motion" (book/acl.md);
* ``arm_setup``: "The dual-arm setup" (book/arm_setup.md);
* ``arm_plane``: "The arm in the plane" (book/arm_plane.md);
* ``arm_space``: "The arm in space" (book/arm_space.md);
* ``arm_streams``: "From streams to a patient's model" (book/arm_streams.md); its helpers that compare a
  reconstruction with the simulated truth (``arm_errors``, ``try_reconstruct``, ``PUBLISHED``) serve the other
  Part II chapters too;
* ``arm_recorded``: "The arm in recorded human movement" (book/arm_recorded.md).
"""
