# Motion capture through vrpn_client_ros, mocap_optitrack, natnet_ros, qualisys... Assumes the
# mocap world is z-up (ENU-like) and the rigid body FLU; for Motive's y-up default say world: yup.
name: vrpn
roles:
  pose:
    - /vrpn_client_node/*/pose
    - /mocap_node/*/pose
    - /natnet_ros/*/pose
    - /qualisys/*/pose
    - /mocap/*/pose
  velocity:
    - /vrpn_client_node/*/twist
