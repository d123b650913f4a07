MODULE T_ROB1
  ! dualweld_sim 0.1.0: scene golden_my2019_positioner, cell my2019_positioner
  ! ABB IRC5, RobotWare 6 RAPID with the MultiMove and Arc options
  ! robot ROB_1 and the positioner STN1 (1 axis: extax eax_a); the weld targets are in wobjTable on STN1
  ! weld targets within 0.05 mm and 0.1 deg of the planned seam; lengths in mm, angles in deg
  ! STN1's base frame in the robot's base (system parameters): [1540,0,400],[0.707106781,0,-0.707106781,0]
  CONST speeddata vAir := [500,500,5000,1000];
  PERS tooldata tTorch := [TRUE,[[0,0,475],[0.923879533,-0.382683432,0,0]],[1,[0,0,50],[1,0,0,0],0,0,0]];
  PERS wobjdata wobjTable := [FALSE,FALSE,"STN1",[[0,0,0],[0,0.707106781,0,0.707106781]],[[0,0,0],[1,0,0,0]]];
  CONST speeddata vApproach := [50,500,5000,1000];
  ! process data (RobotWare 6 Arc): welddata [weld_speed mm/s, org_weld_speed,
  ! main_arc, org_arc]; arcdata [sched, mode, voltage V, wirefeed m/min, control,
  ! current A, ...] from the scene's [schedule] (0: not given, the power source's);
  ! seamdata: ign_move_delay = start dwell, fill_time = crater dwell (s), gas
  ! pre- and postflow 0 (the cell's, not planned); weavedata [shape, type, length,
  ! width, height, dwell_left, dwell_center, dwell_right (mm), ...]
  PERS seamdata seam1 := [0,0,[0,0,0,0,0,0,0,0,0],0,0,0,0,0,[0,0,0,0,0,0,0,0,0],0,0,[0,0,0,0,0,0,0,0,0],0,0,[0,0,0,0,0,0,0,0,0],0];
  PERS welddata weld1 := [10,0,[0,0,0,0,0,0,0,0,0],[0,0,0,0,0,0,0,0,0]];
  PERS weavedata weave1 := [0,0,0,0,0,0,0,0,0,0,0,0,0,0,0];
  ! vWeld: the TCP speed argument of the Arc instructions (RobotWare Arc moves at
  ! welddata's weld_speed while the arc burns)
  CONST speeddata vWeld := [10,500,5000,1000];
  CONST jointtarget j1 := [[0,15,-15,5,55,15],[0,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget j2 := [[5,20,-10,10,60,20],[0,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget p3 := [[-94.9424,-175.3742,197.9412],[0.079340175,-0.203457511,-0.939959469,-0.262271565],[0,0,0,0],[0,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget p4 := [[-94.9424,-118.1675,236.5867],[0.052104875,-0.212072875,-0.966151295,-0.137338465],[0,0,0,0],[15,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget p5 := [[-94.9424,-52.9079,259.1092],[0.023978045,-0.217059613,-0.975812003,-0.010055466],[0,0,0,0],[30,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget j6 := [[0,15,-15,5,55,15],[30,9E9,9E9,9E9,9E9,9E9]];

  PROC main()
    ConfL \On;
    ConfJ \On;
    PathAccLim TRUE \AccMax:=0.0375, TRUE \DecelMax:=0.0375;
    MoveAbsJ j1, vAir \T:=0.1, fine, tTorch;
    MoveAbsJ j2, vAir \T:=0.2, fine, tTorch;
    ArcLStart p3, vApproach, seam1, weld1, fine, tTorch \WObj:=wobjTable;
    ArcCEnd p4, p5, vWeld, seam1, weld1 \Weave:=weave1, fine, tTorch \WObj:=wobjTable;
    MoveAbsJ j6, vAir \T:=0.2, fine, tTorch;
  ENDPROC
ENDMODULE
