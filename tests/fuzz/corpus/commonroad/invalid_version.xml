<?xml version="1.0"?>
<commonRoad commonRoadVersion="2018b" benchmarkID="ZAM_Fuzz-1_1_T-1" timeStepSize="0.1">
  <lanelet id="1">
    <leftBound><point><x>0</x><y>2</y></point><point><x>40</x><y>2</y></point></leftBound>
    <rightBound><point><x>0</x><y>-2</y></point><point><x>40</x><y>-2</y></point></rightBound>
    <laneletType>urban</laneletType>
  </lanelet>
  <dynamicObstacle id="7">
    <type>car</type>
    <shape><rectangle><length>4.5</length><width>1.8</width></rectangle></shape>
    <initialState>
      <position><point><x>10</x><y>0</y></point></position>
      <orientation><exact>0</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>5</exact></velocity>
    </initialState>
    <trajectory>
      <state>
        <position><point><x>10.5</x><y>0</y></point></position>
        <orientation><exact>0</exact></orientation>
        <time><exact>1</exact></time>
        <velocity><exact>5</exact></velocity>
      </state>
    </trajectory>
  </dynamicObstacle>
  <planningProblem id="100">
    <initialState>
      <position><point><x>0</x><y>0</y></point></position>
      <orientation><exact>0</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>8</exact></velocity>
      <yawRate><exact>0</exact></yawRate>
      <slipAngle><exact>0</exact></slipAngle>
    </initialState>
    <goalState>
      <position>
        <rectangle><length>4</length><width>3</width><orientation>0</orientation>
          <center><x>35</x><y>0</y></center></rectangle>
      </position>
      <orientation><intervalStart>-0.2</intervalStart><intervalEnd>0.2</intervalEnd></orientation>
      <time><intervalStart>20</intervalStart><intervalEnd>30</intervalEnd></time>
      <velocity><intervalStart>0</intervalStart><intervalEnd>10</intervalEnd></velocity>
    </goalState>
  </planningProblem>
</commonRoad>
